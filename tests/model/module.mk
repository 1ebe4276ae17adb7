$(eval $(call add_test,test_model_tables,tests/model/test_model_tables.c,cbmodel,))
