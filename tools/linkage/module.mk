# Linkage polynomial fit (paper §IV-A): build/gen/cb_linkage_poly.{h,c} for the joint image and
# the fit report, from the model files (stdlib-only Python, run from the venv where cbtools is
# installed: it reuses tools/model/gen_model_c.py's model loader).
LINKAGE_REPORT := $(GEN)/cb_linkage_fit_report.md
$(GEN)/cb_linkage_poly.c $(GEN)/cb_linkage_poly.h $(LINKAGE_REPORT) &: $(MODEL_SRC) tools/linkage/fit_linkage.py tools/model/gen_model_c.py | $(STAMP_SETUP)
	@mkdir -p $(GEN)
	$(VENV_PY) tools/linkage/fit_linkage.py $(MODEL_SRC) $(GEN) $(LINKAGE_REPORT)
# Refresh the committed copy of the fit report (tests/joint/test_linkage_report.py checks it).
.PHONY: linkage-report
linkage-report: $(LINKAGE_REPORT)
	cp $(LINKAGE_REPORT) tools/linkage/fit_report.md
# Non-collocated force sensors (paper §IV-A L2/L3): push_back (short) with the joint image as
# built and with one built to ignore L2/L3 (sensor reading taken as the rod force), then the
# true-vs-commanded joint torque of both runs (docs/results/fidelity_l2l3.md). ~3 min.
L2L3_BINS := cb_vbus_dump cb_joint_fw cb_wbc_fw cbsim
L2L3_DIR := $(CURDIR)/build/l2l3-compare
.PHONY: l2l3-compare
l2l3-compare: $(addprefix $(OUT)/bin/,$(L2L3_BINS))
	$(MAKE) VARIANT=l2l3off EXTRA_CFLAGS=-DJCTL_SENSOR_COMP_DEFAULT=0.0f \
	  $(addprefix build/l2l3off/bin/,$(L2L3_BINS))
	rm -rf $(L2L3_DIR) && mkdir -p $(L2L3_DIR)
	$(VENV_PY) tools/hil/run.py --scenario push_back --short --no-plots --quiet \
	  --run-dir $(L2L3_DIR)/with_l2l3 || true
	VARIANT=l2l3off $(VENV_PY) tools/hil/run.py --scenario push_back --short --no-plots --quiet \
	  --run-dir $(L2L3_DIR)/ignoring_l2l3 || true
	$(VENV_PY) tools/linkage/hil_torque_tracking.py $(L2L3_DIR)/with_l2l3 $(L2L3_DIR)/ignoring_l2l3
