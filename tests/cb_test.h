/**
 * @file cb_test.h
 * @brief Shared cmocka helpers. cmocka 1.1.5 (Debian 12) has no double-precision compare,
 *        so tolerances are checked here, with both values printed on failure. NaN fails.
 */
#ifndef CB_TEST_H
#define CB_TEST_H

#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

/** |a - b| <= tol (absolute). */
#define assert_near(a, b, tol)                                                                     \
    do {                                                                                           \
        double cbt_a_ = (double)(a), cbt_b_ = (double)(b), cbt_t_ = (double)(tol);                 \
        if (!(fabs(cbt_a_ - cbt_b_) <= cbt_t_)) {                                                  \
            fail_msg("%s = %.17g, %s = %.17g, |diff| = %.3g > %.3g", #a, cbt_a_, #b, cbt_b_,       \
                     fabs(cbt_a_ - cbt_b_), cbt_t_);                                               \
        }                                                                                          \
    } while (0)

/** |a - b| <= rtol * max(|a|, |b|, floor) (relative, with an absolute floor). */
#define assert_rel_near(a, b, rtol, floor)                                                         \
    do {                                                                                           \
        double cbt_a_ = (double)(a), cbt_b_ = (double)(b);                                         \
        double cbt_s_ = fmax(fmax(fabs(cbt_a_), fabs(cbt_b_)), (double)(floor));                   \
        if (!(fabs(cbt_a_ - cbt_b_) <= (double)(rtol)*cbt_s_)) {                                   \
            fail_msg("%s = %.17g, %s = %.17g, rel diff = %.3g > %.3g", #a, cbt_a_, #b, cbt_b_,     \
                     fabs(cbt_a_ - cbt_b_) / cbt_s_, (double)(rtol));                              \
        }                                                                                          \
    } while (0)

#endif /* CB_TEST_H */
