# Shared firmware definitions: status codes, assertion record, config header.
$(eval $(call add_lib,cbcommon,firmware/common/cb_status.c firmware/common/cb_assert.c))
