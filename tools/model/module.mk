# cb_model_dump: prints the compiled firmware tables as JSON (checked against Pinocchio).
$(eval $(call add_prog,cb_model_dump,tools/model/model_dump.c,cbmodel,))
