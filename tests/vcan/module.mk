# make test-vcan: the port-layer suite and stand-in 1 kHz traffic over real SocketCAN (vcan)
# inside QEMU with Debian's kernel; candump -l traces checked on the host (tests/vcan/run.sh).
.PHONY: test-vcan
test-vcan: $(STAMP_SETUP) $(STAMP_VCAN)
	bash tests/vcan/run.sh
