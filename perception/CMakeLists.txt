# pbd::perception — stereo calibration and depth (OpenCV), the organised
# cloud, table plane and object regions (PCL), the octomap of the table
# (OctoMap); histograms, 3DTM and CCH follow with the object-model issue.
# OpenCV, PCL and OctoMap stay out of the public headers (plain structs and
# pimpl), except pcl_access.hpp and octree_access.hpp, which only code that
# wants the PCL cloud or the octomap::OcTree includes. One source per heavy
# dependency, so that an edit rebuilds little.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc calib3d imgcodecs)
find_package(PCL 1.13 REQUIRED COMPONENTS common search kdtree sample_consensus segmentation)
find_package(octomap REQUIRED)

pbd_library(perception
  SOURCES src/error.cpp src/calibration.cpp src/depth.cpp src/range_sgm.cpp src/evaluation.cpp src/cloud.cpp src/table.cpp src/table_map.cpp src/pipeline.cpp src/colour_histograms.cpp src/object_recognition.cpp src/motion.cpp src/pictures.cpp src/template_matching.cpp src/attention.cpp src/object_localisation.cpp src/scene_tracker.cpp
  DEPS pbd::api Eigen3::Eigen
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_calib3d opencv_imgcodecs ${PCL_LIBRARIES} octomap octomath)
# PCL's include folders as SYSTEM (its headers do not build with -Werror), public
# only because pcl_access.hpp includes them.
target_include_directories(pbd_perception SYSTEM PUBLIC ${PCL_INCLUDE_DIRS})
target_compile_definitions(pbd_perception PRIVATE ${PCL_DEFINITIONS})
