# The 3-D math layer (cb_math3.h, header-only) and the support hull (cb_hull): pure C, no heap.
$(eval $(call add_lib,cbmath,firmware/math/cb_hull.c))
