# HIL port: lockstep tick protocol + emulated wiring over POSIX shared memory.
$(eval $(call add_lib,cbportHil,firmware/port/hil/cb_lockstep.c))
