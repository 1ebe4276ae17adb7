# WBC tests: cmocka (C), Eigen references (C++); Pinocchio checks are pytest files here.
$(eval $(call add_test,test_wbc_kin,tests/wbc/test_wbc_kin.c,cbwbc cbmodel cbcommon,))
$(eval $(call add_cxx_test,test_wbc_dist_eigen,tests/wbc/test_wbc_dist_eigen.cpp,cbwbc cbmodel cbcommon,))
$(eval $(call add_test,test_wbc_ctrl,tests/wbc/test_wbc_ctrl.c,cbwbc cbmodel cbcommon,))
