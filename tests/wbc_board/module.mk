# The portable WBC board (firmware/wbc_board) through a recording port: the stop policy
# (issue 21: protective stop, signed re-arm, operator heartbeat).
$(eval $(call add_test,test_wbc_board_stop,tests/wbc_board/test_wbc_board_stop.c,cbwbcboard cbcommand cbwbc cbmath cbcan cbmodel cbcommon,))
