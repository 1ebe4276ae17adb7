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

/* File-scope static: the assertion record is the one piece of global state, by design. */
static const char *s_assert_file;
static const char *s_assert_expr;
static int s_assert_line;

void cb_assert_failed(const char *file, int line, const char *expr)
{
    if (s_assert_file == NULL) {
        s_assert_file = file;
        s_assert_line = line;
        s_assert_expr = expr;
    }
}

const char *cb_assert_last(int *line)
{
    if (line != NULL) {
        *line = s_assert_line;
    }
    (void)s_assert_expr;
    return s_assert_file;
}
