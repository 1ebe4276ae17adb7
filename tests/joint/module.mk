# Joint image tests (issue 5): polynomials, safety paths, closed loop against cbhyd.
$(OUT)/obj/tests/joint/%.o $(OUT)/obj/tests/hydraulics/%.o: CFLAGS += -Ifirmware/joint -Ihil/hydraulics -Itests/joint
$(OUT)/obj/tests/joint/%.o $(OUT)/obj/tests/hydraulics/%.o: $(GEN)/cb_linkage_poly.h
$(eval $(call add_test,test_jctl_poly,tests/joint/test_jctl_poly.c,cbjoint cbhyd cbmodel cbcommon,))
$(eval $(call add_test,test_jctl_safety,tests/joint/test_jctl_safety.c,cbjoint cbmodel cbcommon,))
$(eval $(call add_test,test_jctl_closed_loop,tests/joint/test_jctl_closed_loop.c tests/joint/jl_plant.c,cbjoint cbhyd cbmodel cbcommon,))
$(eval $(call add_prog,bench_joint,tests/joint/bench_joint.c,cbjoint cbhyd cbmodel cbcommon,))
