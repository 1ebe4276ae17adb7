# Hydraulic actuator model (servo valve + cylinder + linkage) for the emulator: host, double.
$(eval $(call add_lib,cbhyd,hil/hydraulics/hyd.c))
