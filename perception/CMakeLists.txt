# perception/: stereo images to objects on a table (one library per folder).
#   error/      PerceptionError, the typed error of every perception library
#   stereo/     calibration and depth (OpenCV, private)
#   scene/      organised cloud, table plane and regions, octomap (PCL, OctoMap)
#   objects/    hue and CCH histograms, 3D template matching, recognition,
#               localisation, motion detection, the object library
#   attention/  the analysis at an attention point
#   tracking/   the scene tracker
# OpenCV, PCL and OctoMap stay out of the public headers (plain structs and
# pimpl), except scene/pcl_access.hpp and scene/octree_access.hpp, which only
# code that wants the PCL cloud or the octomap::OcTree includes.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc calib3d imgcodecs)
find_package(PCL 1.13 REQUIRED COMPONENTS common search kdtree sample_consensus segmentation)
find_package(octomap REQUIRED)
add_subdirectory(error)
add_subdirectory(stereo)
add_subdirectory(scene)
add_subdirectory(objects)
add_subdirectory(attention)
add_subdirectory(tracking)
