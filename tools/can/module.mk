# CAN trace tools: vbus recorder (candump -l format per bus). Python helpers: busload.py,
# check_trace.py, gen_dbc.py (docs/can.md).
$(eval $(call add_prog,cb_vbus_dump,tools/can/cb_vbus_dump.c,cbcanport cbcommon,))
