$(eval $(call add_test,test_lockstep,tests/lockstep/test_lockstep.c,cbportHil cbcommon,-pthread -lrt))
$(eval $(call add_prog,bench_lockstep,tests/lockstep/bench_lockstep.c,cbportHil cbcommon,-pthread -lrt))
# the real-time statistics histogram against numpy (tests/lockstep/test_rt_stats.py)
$(eval $(call add_prog,rt_stats_tool,tests/lockstep/rt_stats_tool.c,cbportHil cbcommon,-pthread -lrt))
