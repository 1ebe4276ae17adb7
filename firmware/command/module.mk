# Operator command validation + mode state machine (pure C, no I/O, no heap).
$(eval $(call add_lib,cbcommand,firmware/command/cmd_sm.c))
