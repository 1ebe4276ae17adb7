# Whole-body controller library (paper §II-III): pure C, double, no heap, no I/O.
WBC_SRCS := firmware/wbc/wbc.c firmware/wbc/wbc_kin.c firmware/wbc/wbc_dist.c firmware/wbc/wbc_est.c firmware/wbc/wbc_imuchk.c firmware/wbc/wbc_comest.c firmware/wbc/posbal.c
$(eval $(call add_lib,cbwbc,$(WBC_SRCS)))
