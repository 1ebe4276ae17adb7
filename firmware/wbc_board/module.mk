# The portable WBC board (wbc_board.h): supervisor, health, supply, DESCENT, commands,
# setpoints, CAN schedule. Pure C, no heap, no OS; I/O through firmware/port/cb_board_wbc.h.
$(eval $(call add_lib,cbwbcboard,firmware/wbc_board/wbc_board.c firmware/wbc_board/wbc_board_text.c))
