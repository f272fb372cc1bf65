/* A minimal test runner for the firmware core: CHECK macros that count failures and name the
 * file and line; each test is a function listed in run_tests.c. */
#ifndef RT_TEST_H
#define RT_TEST_H

#include <stdio.h>

extern int rt_test_failures;
extern int rt_test_checks;

#define CHECK(cond)                                                                  \
    do {                                                                             \
        rt_test_checks++;                                                            \
        if (!(cond)) {                                                               \
            rt_test_failures++;                                                      \
            fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
        }                                                                            \
    } while (0)

#define CHECK_EQ(a, b)                                                                \
    do {                                                                              \
        long long rt_a_ = (long long)(a), rt_b_ = (long long)(b);                     \
        rt_test_checks++;                                                             \
        if (rt_a_ != rt_b_) {                                                         \
            rt_test_failures++;                                                       \
            fprintf(stderr, "%s:%d: %s == %s failed: %lld != %lld\n", __FILE__,       \
                    __LINE__, #a, #b, rt_a_, rt_b_);                                  \
        }                                                                             \
    } while (0)

/* the shared protocol vectors (tests/protocol_vectors.txt), read by run_tests.c */
#define RT_VEC_MAX_LINES 256
#define RT_VEC_MAX_FIELDS 40
#define RT_VEC_FIELD_LEN 300
typedef struct {
    int n;
    char field[RT_VEC_MAX_FIELDS][RT_VEC_FIELD_LEN];
} rt_vec_line_t;

typedef struct {
    int n;
    rt_vec_line_t line[RT_VEC_MAX_LINES];
} rt_vectors_t;

/* hex string -> bytes; returns the byte count or -1 */
int rt_hex(const char *hex, unsigned char *out, int max);

void test_frame(const rt_vectors_t *v);
void test_core(const rt_vectors_t *v);

#endif
