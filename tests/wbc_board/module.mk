# The portable WBC board against a fake port (firmware/wbc_board): detection times, reactions.
$(eval $(call add_test,test_wbc_board,tests/wbc_board/test_wbc_board.c,cbwbcboard cbcommand cbwbc cbmath cbcan cbmodel cbcommon,))
# The same board through a recording port: the stop policy (issue 21: protective stop, signed
# re-arm, operator heartbeat).
$(eval $(call add_test,test_wbc_board_stop,tests/wbc_board/test_wbc_board_stop.c,cbwbcboard cbcommand cbwbc cbmath cbcan cbmodel cbcommon,))
