# Operator command validation + mode state machine (pure C, no I/O, no heap). Links after
# it: cbmath (the support hull is cb_hull_build, firmware/math, the one hull of the project).
$(eval $(call add_lib,cbcommand,firmware/command/cmd_sm.c firmware/command/cmd_auth.c))
