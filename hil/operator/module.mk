# The scripted operator of a HIL run, linked into cb_wbc_fw (HIL only, never in a bare-metal
# image): the scenario's command timeline and trajectories (operator_script), the operator
# faults of its fault plan (operator_faults), the position-based baseline's scenario section
# and log (posbal_app), the CoM estimator's section and log (comest_app, issue 26).
# Static allocation like firmware/ (cJSON allocates inside itself, once
# at start).
HIL_OPERATOR_SRCS := hil/operator/operator_script.c hil/operator/operator_faults.c hil/operator/posbal_app.c \
  hil/operator/comest_app.c hil/operator/imuchk_app.c
$(eval $(call add_lib,cbhiloperator,$(HIL_OPERATOR_SRCS)))
$(call objs,$(HIL_OPERATOR_SRCS)): $(LCM_C_HDRS)
# held to firmware's rule (no heap of its own): make check-static checks these objects too
FIRMWARE_OBJS += $(call objs,$(HIL_OPERATOR_SRCS))
