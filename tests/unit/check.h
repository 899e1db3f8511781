/* check.h - the assert header of the test programs: each CHECK prints file, line and both
 * values when it fails, and CHECK_SUMMARY() prints "N passed, N failed" last and returns the
 * exit status (0 only if nothing failed). Nothing here aborts: a test reports every failure. */
#ifndef DEMQ_TEST_CHECK_H
#define DEMQ_TEST_CHECK_H

#include <math.h>
#include <stdio.h>

static int check_n_passed, check_n_failed;

#define CHECK(cond)                                                                                \
    do {                                                                                           \
        if (cond) {                                                                                \
            check_n_passed++;                                                                      \
        } else {                                                                                   \
            check_n_failed++;                                                                      \
            printf("%s:%d: FAILED: %s\n", __FILE__, __LINE__, #cond);                              \
        }                                                                                          \
    } while (0)

/* |got - want| <= tol */
#define CHECK_NEAR(got, want, tol)                                                                 \
    do {                                                                                           \
        double check_g_ = (got), check_w_ = (want), check_t_ = (tol);                              \
        if (fabs(check_g_ - check_w_) <= check_t_) {                                               \
            check_n_passed++;                                                                      \
        } else {                                                                                   \
            check_n_failed++;                                                                      \
            printf("%s:%d: FAILED: %s = %.17g, want %s = %.17g +- %.3g (off by %.3g)\n", __FILE__, \
                   __LINE__, #got, check_g_, #want, check_w_, check_t_, check_g_ - check_w_);      \
        }                                                                                          \
    } while (0)

/* |got - want| <= rel * |want| */
#define CHECK_REL(got, want, rel)                                                                  \
    do {                                                                                           \
        double check_w2_ = (want);                                                                 \
        CHECK_NEAR(got, check_w2_, (rel)*fabs(check_w2_));                                         \
    } while (0)

#define CHECK_EQ_INT(got, want)                                                                    \
    do {                                                                                           \
        long long check_gi_ = (long long)(got), check_wi_ = (long long)(want);                     \
        if (check_gi_ == check_wi_) {                                                              \
            check_n_passed++;                                                                      \
        } else {                                                                                   \
            check_n_failed++;                                                                      \
            printf("%s:%d: FAILED: %s = %lld, want %s = %lld\n", __FILE__, __LINE__, #got,         \
                   check_gi_, #want, check_wi_);                                                   \
        }                                                                                          \
    } while (0)

/* Prints the values a test measured, so a passing run also shows its figures. */
#define NOTE(...)                                                                                  \
    do {                                                                                           \
        printf("  note: ");                                                                        \
        printf(__VA_ARGS__);                                                                       \
        printf("\n");                                                                              \
    } while (0)

#define CHECK_SUMMARY()                                                                            \
    (printf("%d passed, %d failed\n", check_n_passed, check_n_failed), check_n_failed ? 1 : 0)

#endif
