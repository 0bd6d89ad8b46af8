# pbd::perception::scene — organised cloud, table plane and object regions,
# the octomap of the table, the depth pipeline and its evaluation.
pbd_library(perception_scene
  SOURCES src/cloud.cpp src/table.cpp src/table_map.cpp src/pipeline.cpp src/evaluation.cpp
  DEPS pbd::perception::stereo
  PRIVATE_DEPS ${PCL_LIBRARIES} octomap octomath)
# PCL's include folders as SYSTEM (its headers do not build with -Werror),
# public only because pcl_access.hpp includes them.
target_include_directories(pbd_perception_scene SYSTEM PUBLIC ${PCL_INCLUDE_DIRS})
target_compile_definitions(pbd_perception_scene PRIVATE ${PCL_DEFINITIONS})
