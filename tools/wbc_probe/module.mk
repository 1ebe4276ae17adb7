# wbc_probe: JSON lines -> WBC step -> JSON lines (docs/wbc_probe.md).
$(eval $(call add_prog,wbc_probe,tools/wbc_probe/wbc_probe.c tools/wbc_probe/jsonl.c,cbwbc cbmath cbmodel cbcommon,))
$(eval $(call add_bin_link,wbc_probe))  # the name the issue uses
