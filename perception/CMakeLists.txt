# pbd::perception — stereo depth, table segmentation, octomap, histograms, 3DTM, CCH.
# Filled by the stereo/octomap and object-model issues; until then an interface
# target so that services can already link it.
add_library(pbd_perception INTERFACE)
add_library(pbd::perception ALIAS pbd_perception)
target_link_libraries(pbd_perception INTERFACE pbd::api)
