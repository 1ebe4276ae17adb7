# wbc_probe: JSON lines -> WBC step -> JSON lines (docs/wbc_probe.md).
$(eval $(call add_prog,wbc_probe,tools/wbc_probe/wbc_probe.c tools/wbc_probe/jsonl.c,cbwbc cbmodel cbcommon,))
# The issue names build/bin/wbc_probe: a link to the release build.
ifeq ($(VARIANT),rel)
build/bin/wbc_probe: $(OUT)/bin/wbc_probe
	@mkdir -p $(@D)
	ln -sf ../rel/bin/wbc_probe $@
ALL_BINS += build/bin/wbc_probe
endif
