// The scale space of a tensor field as a mip pyramid (see lib/scale_space.wgsl). Shared by
// the scale-space and scale-selection nodes.
alias PyramidTarget = texture_storage_2d<rgba32float, write>;
#include "lib/pyramid_passes.wgsl"
