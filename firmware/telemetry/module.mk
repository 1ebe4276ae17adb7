# Linux port: LCM telemetry, a wait-free SPSC ring (tlm_queue, pure C11) + publisher side
# thread (tlm, LCM + pthreads), and the flight recorder (cb_recorder: the same ring, a writer
# thread: no file I/O on the 1 kHz loop), and cb_rawrec (fixed-size binary records, a ring of
# slots filled in place, a writer thread: the WBC golden vectors of docs/mcu.md).
# Link: cbtelemetry cbcommand cbwbc cblcmtypes cbmodel cbcommon, LDLIBS $(LCM_LDLIBS).
TLM_SRCS := firmware/telemetry/tlm_queue.c firmware/telemetry/tlm.c firmware/telemetry/cb_recorder.c \
  firmware/telemetry/cb_rawrec.c
$(call objs,$(TLM_SRCS)): $(LCM_C_HDRS)
$(eval $(call add_lib,cbtelemetry,$(TLM_SRCS)))
