# WBC tests: cmocka (C), Eigen references (C++); Pinocchio checks are pytest files here.
$(eval $(call add_test,test_wbc_kin,tests/wbc/test_wbc_kin.c tests/wbc/wbc_inertia_ref.c,cbwbc cbmath cbmodel cbcommon,))
$(eval $(call add_cxx_test,test_wbc_dist_eigen,tests/wbc/test_wbc_dist_eigen.cpp,cbwbc cbmath cbmodel cbcommon,))
$(eval $(call add_test,test_wbc_ctrl,tests/wbc/test_wbc_ctrl.c,cbwbc cbmath cbmodel cbcommon,))
$(eval $(call add_test,test_posbal,tests/wbc/test_posbal.c,cbwbc cbmath cbmodel cbcommon,))
$(eval $(call add_test,test_wbc_orient,tests/wbc/test_wbc_orient.c,cbwbc cbmath cbmodel cbcommon,))
$(eval $(call add_test,test_wbc_comest,tests/wbc/test_wbc_comest.c,cbwbc cbmath cbmodel cbcommon,))
$(eval $(call add_test,test_wbc_imuchk,tests/wbc/test_wbc_imuchk.c,cbwbc cbmath cbmodel cbcommon,))
# Benchmarks (make bench): wbc_step timing + heap allocation count (malloc wrapped by ld).
$(eval $(call add_prog,bench_wbc,tests/wbc/bench_wbc.c,cbwbc cbmath cbmodel cbcommon,-Xlinker --wrap=malloc -Xlinker --wrap=calloc -Xlinker --wrap=realloc -Xlinker --wrap=free))
# Pinocchio C++ comparison (DESIGN.md §3 build notes), only where the venv's pin wheel exists.
# Not in ALL_BINS: the Pinocchio headers take minutes to compile, so only `make bench` builds
# it (release variant).
WBC_PIN_PREFIX := .venv/lib/python3.11/site-packages/cmeel.prefix
ifeq ($(VARIANT),rel)
ifneq ($(wildcard $(WBC_PIN_PREFIX)/include/pinocchio/config.hpp),)
$(OUT)/obj/tests/wbc/bench_wbc_pinocchio.o: CXXFLAGS += -isystem $(WBC_PIN_PREFIX)/include \
  -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_MPL_LIMIT_LIST_SIZE=30 \
  -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 -DNDEBUG -Wno-shadow
$(OUT)/bin/bench_wbc_pinocchio: $(OUT)/obj/tests/wbc/bench_wbc_pinocchio.o $(LIB_cbwbc) $(LIB_cbmodel) $(LIB_cbcommon)
	@mkdir -p $(@D)
	$(CXX) -o $@ $^ -L$(WBC_PIN_PREFIX)/lib -Wl,-rpath,$(abspath $(WBC_PIN_PREFIX)/lib) \
	  -lpinocchio_parsers -lpinocchio_default -lurdfdom_model -lconsole_bridge -ltinyxml2 -lm
bench: $(OUT)/bin/bench_wbc_pinocchio
endif
endif
