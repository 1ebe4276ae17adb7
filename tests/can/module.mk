# CAN codec / validator unit tests; DBC round-trip helper for tests/can/test_can_dbc.py.
CAN_LIBS := cbcan cbmodel cbcommon
$(eval $(call add_test,test_cb_can_frames,tests/can/test_cb_can_frames.c,$(CAN_LIBS),))
$(eval $(call add_test,test_cb_can_rx,tests/can/test_cb_can_rx.c,$(CAN_LIBS),))
$(eval $(call add_prog,can_codec_vectors,tests/can/can_codec_vectors.c,$(CAN_LIBS),))
$(eval $(call add_test,test_can_port,tests/can/test_can_port.c,cbcanport $(CAN_LIBS),))
$(eval $(call add_prog,cb_can_standin,tests/can/cb_can_standin.c,cbcanport $(CAN_LIBS),))
$(eval $(call add_test,test_can_e2e_flips,tests/can/test_can_e2e_flips.c,$(CAN_LIBS),))
