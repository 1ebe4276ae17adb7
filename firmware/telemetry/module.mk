# LCM telemetry: wait-free SPSC ring (tlm_queue, pure C11) + publisher side thread (tlm, LCM +
# pthreads). Link: cbtelemetry cbcommand cblcmtypes cbmodel cbcommon, LDLIBS $(LCM_LDLIBS).
TLM_SRCS := firmware/telemetry/tlm_queue.c firmware/telemetry/tlm.c
$(call objs,$(TLM_SRCS)): $(LCM_C_HDRS)
$(eval $(call add_lib,cbtelemetry,$(TLM_SRCS)))
