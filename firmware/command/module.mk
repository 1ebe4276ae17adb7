# Operator command validation + mode state machine (pure C, no I/O, no heap). Links after
# it: cbwbc (the support hull is wbc_hull_build, the one hull of the project).
$(eval $(call add_lib,cbcommand,firmware/command/cmd_sm.c firmware/command/cmd_auth.c))
