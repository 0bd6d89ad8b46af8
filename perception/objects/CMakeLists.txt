# pbd::perception::objects — hue and colour co-occurrence histograms, 3D
# template matching, recognition, localisation, motion detection, pictures.
pbd_library(perception_objects
  SOURCES src/colour_histograms.cpp src/template_matching.cpp src/object_recognition.cpp
          src/object_localisation.cpp src/motion.cpp src/pictures.cpp
  DEPS pbd::perception::scene
  PRIVATE_DEPS ${PCL_LIBRARIES})
target_compile_definitions(pbd_perception_objects PRIVATE ${PCL_DEFINITIONS})
