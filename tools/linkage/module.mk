# Linkage polynomial fit (paper §IV-A): build/gen/cb_linkage_poly.{h,c} for the joint image and
# the fit report, from the model files. Stdlib-only Python (no venv needed).
LINKAGE_REPORT := $(GEN)/cb_linkage_fit_report.md
$(GEN)/cb_linkage_poly.c $(GEN)/cb_linkage_poly.h $(LINKAGE_REPORT) &: $(MODEL_SRC) tools/linkage/fit_linkage.py tools/model/gen_model_c.py
	@mkdir -p $(GEN)
	python3 tools/linkage/fit_linkage.py $(MODEL_SRC) $(GEN) $(LINKAGE_REPORT)
# Refresh the committed copy of the fit report (tests/joint/test_linkage_report.py checks it).
.PHONY: linkage-report
linkage-report: $(LINKAGE_REPORT)
	cp $(LINKAGE_REPORT) tools/linkage/fit_report.md
