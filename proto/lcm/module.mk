# LCM types (proto/lcm/*.lcm) -> generated C / Python / Java under build/gen/lcm/, a types jar
# for lcm-spy and the C library of encoders/decoders (LIB_cblcmtypes). Included by the top
# Makefile before every other module.mk, so all of them can use LCM_C_HDRS and cblcmtypes.
# `make spy` / `make spy-shot` live in tools/lcm/module.mk.
#
# C and Java come from Debian's lcm-gen 1.3.1 (matching liblcm-dev / lcm.jar 1.3.1), Python
# from the venv's lcm-gen 1.5.3 (matching the venv's lcm module); tests/lcm checks that the
# encodings agree. C is generated with --c-no-pubsub: firmware encodes into static buffers and
# calls lcm_publish itself (lcm-gen's X_publish mallocs). Include the headers as
#   #include "lcm/c/cblcm_wbc_state.h"        (-Ibuild/gen is on every compile line)
# and make objects that include them depend on $(LCM_C_HDRS) (they are generated).

LCM_GEN_DEB := /usr/bin/lcm-gen
LCM_GEN_PY := .venv/bin/lcm-gen
LCM_JAR := /usr/share/java/lcm.jar
LCM_SRC := $(sort $(wildcard proto/lcm/*.lcm))
LCM_TYPES := $(basename $(notdir $(LCM_SRC)))
LCM_GEN := $(GEN)/lcm
LCM_C_SRCS := $(patsubst %,$(LCM_GEN)/c/cblcm_%.c,$(LCM_TYPES))
LCM_C_HDRS := $(patsubst %,$(LCM_GEN)/c/cblcm_%.h,$(LCM_TYPES))
LCM_PY := $(patsubst %,$(LCM_GEN)/python/cblcm/%.py,$(LCM_TYPES)) $(LCM_GEN)/python/cblcm/__init__.py
LCM_TYPES_JAR := $(LCM_GEN)/cblcm_types.jar
# liblcm 1.3.1's pkg-config file needs glib's .pc files (libglib2.0-dev); link it directly.
LCM_LDLIBS := -llcm -lpthread

$(LCM_C_SRCS) $(LCM_C_HDRS) &: $(LCM_SRC) | $(STAMP_SETUP)
	@rm -rf $(LCM_GEN)/c && mkdir -p $(LCM_GEN)/c
	$(LCM_GEN_DEB) -c --c-no-pubsub --c-cpath $(LCM_GEN)/c --c-hpath $(LCM_GEN)/c $(LCM_SRC)

$(LCM_PY) &: $(LCM_SRC) | $(STAMP_SETUP)
	@rm -rf $(LCM_GEN)/python && mkdir -p $(LCM_GEN)/python
	$(LCM_GEN_PY) -p --ppath $(LCM_GEN)/python $(LCM_SRC)

$(LCM_TYPES_JAR): $(LCM_SRC) | $(STAMP_SETUP)
	@rm -rf $(LCM_GEN)/java && mkdir -p $(LCM_GEN)/java/classes
	$(LCM_GEN_DEB) -j --jpath $(LCM_GEN)/java $(LCM_SRC)
	javac -nowarn -cp $(LCM_JAR) -d $(LCM_GEN)/java/classes $(LCM_GEN)/java/cblcm/*.java
	jar cf $@ -C $(LCM_GEN)/java/classes .

# Generated code: keep our warnings but not -Wpedantic (function/void* casts in the hash
# helpers) or unused-parameter (empty cleanup functions). Sections so unused copy/destroy
# (the only allocating functions left) can be dropped by --gc-sections.
$(OUT)/obj/$(LCM_GEN)/c/%.o: CFLAGS += -Wno-pedantic -Wno-unused-parameter -ffunction-sections
$(call objs,$(LCM_C_SRCS)): $(LCM_C_HDRS)
$(eval $(call add_lib,cblcmtypes,$(LCM_C_SRCS)))

ALL_BINS += $(LCM_PY) $(LCM_TYPES_JAR)

