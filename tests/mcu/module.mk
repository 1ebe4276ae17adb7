# make test-mcu (docs/mcu.md): bare-metal images cross-built (firmware/port/mcu/module.mk),
# golden vectors recorded on the host, replayed on the host and in QEMU, compared field by
# field; sizes, stack and instruction counts checked against the budgets (tests/mcu/run.sh).
$(OUT)/obj/tests/mcu/%.o: CFLAGS += -Ihil/hydraulics -Itests/joint -Ifirmware/joint
$(OUT)/obj/tests/mcu/%.o: $(GEN)/cb_linkage_poly.h
$(eval $(call add_prog,jgolden_gen,tests/mcu/jgolden_gen.c tests/joint/jl_plant.c,cbjoint cbcan cbhyd cbmodel cbcommon,))
$(eval $(call add_prog,jgolden_cmp,tests/mcu/jgolden_cmp.c,,))
# The joint board app and the replay board built for the host (same sources as the M4F image).
$(OUT)/obj/firmware/apps/joint_board_main.o: CFLAGS += -Dmain=cb_app_main
$(eval $(call add_prog,cb_joint_replay_host,firmware/apps/joint_board_main.c firmware/replay/board_replay.c firmware/port/mcu/cm_can_mailbox.c firmware/port/mcu/cm_board_util.c tests/mcu/cm_hostio_posix.c,cbjoint cbcan cbmodel cbcommon,))
# The WBC board app and its QEMU board built for the host (same sources as the M7 board image).
$(OUT)/obj/firmware/apps/wbc_board_main.o: CFLAGS += -Dmain=cb_app_main
$(eval $(call add_prog,cb_wbc_board_host,firmware/apps/wbc_board_main.c firmware/port/mcu/board_wbc_qemu.c firmware/port/mcu/cm_can_mailbox.c firmware/port/mcu/cm_board_util.c tests/mcu/cm_hostio_posix.c,cbwbcboard cbcommand cbwbc cbmath cbcan cbmodel cbcommon,))
# The PIL WBC board image built for the host (run.py --pil host): the bridge's own check, whose
# closed loop must reproduce the host cb_wbc_fw run bit for bit (docs/mcu.md).
$(OUT)/obj/firmware/apps/wbc_pil_main.o: CFLAGS += -Dmain=cb_app_main
$(eval $(call add_prog,cb_wbc_pil_host,firmware/apps/wbc_pil_main.c firmware/apps/wbc_pil_board.c firmware/port/mcu/cm_board_util.c tests/mcu/cm_hostio_posix.c,cbwbcboard cbcommand cbwbc cbmath cbcan cbmodel cbcommon,))

.PHONY: test-mcu
test-mcu: $(STAMP_SETUP) $(STAMP_MCU)
	bash tests/mcu/run.sh
# wbc_step golden run on the host (the reference of the M7 and AArch64 runs) and its comparator.
$(OUT)/obj/tests/mcu/wbc_replay.o: CFLAGS += -Dmain=cb_app_main
$(eval $(call add_prog,cb_wbc_replay_host,tests/mcu/wbc_replay.c tests/mcu/cm_hostio_posix.c,cbwbc cbmath cbmodel cbcommon,))
$(eval $(call add_prog,wgolden_cmp,tests/mcu/wgolden_cmp.c,,))
# The WBC golden-vector recording: record format (cm_wbc_replay.h) and recorder (cb_rawrec).
$(eval $(call add_test,test_wbc_rec,tests/mcu/test_wbc_rec.c,cbtelemetry cbwbc cbmath cbmodel cbcommon,-pthread))

# Golden vectors from a push_back HIL run (one board, JOINT=name; ~2 min, not in make test).
.PHONY: test-mcu-hil
test-mcu-hil: $(STAMP_SETUP) $(STAMP_MCU)
	bash tests/mcu/run_hil.sh
