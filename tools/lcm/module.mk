# lcm-spy on the live run (`make spy`) and its headless screenshot (`make spy-shot`).
# Types and generation: proto/lcm/module.mk.

# ---- lcm-spy -----------------------------------------------------------------------------
# Debian's /usr/bin/lcm-spy passes -Xincgc (rejected by Java 17) and names a jchart2d.jar that
# is not installed; the venv's lcm wheel ships jchart2d 3.2.2 (the version Debian built with).
LCM_URL ?= $(if $(LCM_DEFAULT_URL),$(LCM_DEFAULT_URL),tcpq://127.0.0.1:7700)
JCHART2D_JAR = $(firstword $(wildcard /usr/share/java/jchart2d.jar .venv/lib/python3*/site-packages/share/java/jchart2d-*.jar))
SPY_CP = $(LCM_JAR):$(JCHART2D_JAR):$(LCM_TYPES_JAR)

.PHONY: spy spy-shot spy-shot-demo
spy: $(LCM_TYPES_JAR) | $(STAMP_SETUP)
	java -Djava.net.preferIPv4Stack=true -Xmx256m -cp $(SPY_CP) lcm.spy.Spy -l $(LCM_URL)

# Headless screenshot of lcm-spy decoding the project's channels of a live HIL run
# (push_back, paced to real time) -> docs/spy.png; `make spy-shot-demo` uses the demo publisher.
spy-shot: $(LCM_TYPES_JAR) $(LCM_PY) | $(STAMP_SETUP) $(STAMP_SPY) hil
	SPY_CP="$(SPY_CP)" $(VENV_PY) tools/lcm/spy_shot.py tools/hil/run.py docs/spy.png
spy-shot-demo: $(LCM_TYPES_JAR) $(LCM_PY) $(OUT)/bin/cb_tlm_demo | $(STAMP_SETUP) $(STAMP_SPY)
	SPY_CP="$(SPY_CP)" $(VENV_PY) tools/lcm/spy_shot.py $(OUT)/bin/cb_tlm_demo docs/spy.png

# ---- demo publisher + push benchmark -------------------------------------------------------
$(call objs,tools/lcm/tlm_demo.c tools/lcm/bench_tlm_push.c): $(LCM_C_HDRS)
TLM_LIBS := cbtelemetry cbcommand cbmath cblcmtypes cbmodel cbcommon
$(eval $(call add_prog,cb_tlm_demo,tools/lcm/tlm_demo.c,$(TLM_LIBS),$(LCM_LDLIBS)))
$(eval $(call add_prog,bench_tlm_push,tools/lcm/bench_tlm_push.c,$(TLM_LIBS),$(LCM_LDLIBS)))

# ---- the tcpq hub ---------------------------------------------------------------------------
# cb_lcm_hub replaces lcm.lcm.TCPService for every run and test (why: its header comment).
$(eval $(call add_prog,cb_lcm_hub,tools/lcm/cb_lcm_hub.c,,))
