# The compiled parameter tables as JSON (issue 23 item 6; tests/tools/test_params.py compares
# cbtools.params's reading of firmware/*/*.def with it).
$(eval $(call add_prog,cb_param_table,tests/params/param_table_dump.c,cbhiloperator cbwbcboard cbwbc cbjoint cbcommand cbfaultplan cbcan cbmath cbmodel cbcommon,-lcjson -lm))
