# pbd::perception::attention — what the stereo/colour analysis makes of an
# attention point (Ogawara et al. §3.2, §3.4), and the trained object library.
pbd_library(perception_attention SOURCES src/attention.cpp DEPS pbd::perception::objects)
