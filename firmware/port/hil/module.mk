# HIL port: lockstep tick protocol + emulated wiring over POSIX shared memory.
$(eval $(call add_lib,cbportHil,firmware/port/hil/cb_lockstep.c firmware/port/hil/cb_rt_stats.c))
# The scenario document, read once per process (cb_scenario), and its fault plan (issue 11,
# docs/faults.md): parsed by every HIL process; needs -lcjson.
$(eval $(call add_lib,cbfaultplan,firmware/port/hil/cb_fault_plan.c firmware/port/hil/cb_scenario.c))
