# Hydraulic actuator model tests (issue 4, "Hydraulics, per joint").

$(eval $(call add_test,test_hyd_geometry,tests/hydraulics/test_hyd_geometry.c,cbhyd cbmodel cbcommon,))
$(eval $(call add_test,test_hyd_valve,tests/hydraulics/test_hyd_valve.c,cbhyd cbmodel cbcommon,))
$(eval $(call add_test,test_hyd_pressure,tests/hydraulics/test_hyd_pressure.c tests/joint/jl_plant.c,cbjoint cbhyd cbmodel cbcommon,))
