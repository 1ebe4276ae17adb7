# The portable WBC board against a fake port (firmware/wbc_board): detection times, reactions.
$(eval $(call add_test,test_wbc_board,tests/wbc_board/test_wbc_board.c,cbwbcboard cbcommand cbwbc cbmath cbcan cbmodel cbcommon,))
