$(eval $(call add_test,test_lockstep,tests/lockstep/test_lockstep.c,cbportHil cbcommon,-pthread -lrt))
$(eval $(call add_prog,bench_lockstep,tests/lockstep/bench_lockstep.c,cbportHil cbcommon,-pthread -lrt))
