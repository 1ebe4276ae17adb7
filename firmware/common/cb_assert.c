/* The assertion record and its handler (cb_assert.h). */
#include "cb_assert.h"

#include <stddef.h>

/* File-scope static: the assertion record is the one piece of global state, by design. */
static const char *s_assert_file;
static const char *s_assert_expr;
static int s_assert_line;
static unsigned s_assert_count;
static cb_assert_handler_t s_handler;

void cb_assert_failed(const char *file, int line, const char *expr)
{
    if (s_assert_file == NULL) {
        s_assert_file = file;
        s_assert_line = line;
        s_assert_expr = expr;
    }
    if (s_assert_count < ~0u) {
        s_assert_count++;
    }
    if (s_handler != NULL) {
        s_handler(file, line, expr);
    }
}

const char *cb_assert_last(int *line)
{
    if (line != NULL) {
        *line = s_assert_line;
    }
    return s_assert_file;
}

const char *cb_assert_last_expr(void)
{
    return s_assert_expr;
}

unsigned cb_assert_count(void)
{
    return s_assert_count;
}

void cb_assert_set_handler(cb_assert_handler_t handler)
{
    s_handler = handler;
}

void cb_assert_reset(void)
{
    s_assert_file = NULL;
    s_assert_expr = NULL;
    s_assert_line = 0;
    s_assert_count = 0;
}
