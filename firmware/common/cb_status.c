#include "cb_status.h"

#include <stddef.h>

const char *cb_status_str(int status)
{
    switch (status) {
    case CB_OK: return "CB_OK";
    case CB_ERR_ARG: return "CB_ERR_ARG";
    case CB_ERR_NAN: return "CB_ERR_NAN";
    case CB_ERR_RANGE: return "CB_ERR_RANGE";
    case CB_ERR_SINGULAR: return "CB_ERR_SINGULAR";
    case CB_ERR_TIMEOUT: return "CB_ERR_TIMEOUT";
    case CB_ERR_FRAME: return "CB_ERR_FRAME";
    case CB_ERR_STATE: return "CB_ERR_STATE";
    case CB_ERR_IO: return "CB_ERR_IO";
    case CB_ERR_UNSUPPORTED: return "CB_ERR_UNSUPPORTED";
    case CB_ERR_FAULT: return "CB_ERR_FAULT";
    default: return "CB_ERR_UNKNOWN";
    }
}

/* cb_assert_failed / cb_assert_last: cb_assert.c (the record and its handler). */
