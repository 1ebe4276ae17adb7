# CAN trace tools: vbus recorder (candump -l format per bus). Python helpers: busload.py,
# check_trace.py, gen_dbc.py (docs/can.md).
$(eval $(call add_prog,cb_vbus_dump,tools/can/cb_vbus_dump.c,cbcanport cbcommon,))
# The C view of the CAN layout (IDs, lengths, signal bits and scales, bus map), generated from
# the one description tools/can/cb_can_layout.py (gen_dbc.py writes proto/cb.dbc from it).
$(GEN)/cb_can_layout.h: tools/can/cb_can_layout.py tools/can/gen_can_layout_c.py $(GEN)/cb_model.h | $(STAMP_SETUP)
	$(VENV_PY) tools/can/gen_can_layout_c.py $@
GENERATED_HEADERS += $(GEN)/cb_can_layout.h
