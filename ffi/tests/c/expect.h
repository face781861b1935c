/*
 * The pass/fail counters and EXPECT of the C and C++ test programs: a failed check prints
 * its file, line and condition and counts; the program prints "N passed, M failed".
 */
#ifndef BC_TEST_EXPECT_H
#define BC_TEST_EXPECT_H

#include <stdio.h>

static int passed = 0, failed = 0;

#define EXPECT(cond)                                                            \
    do {                                                                        \
        if (cond) {                                                             \
            ++passed;                                                           \
        } else {                                                                \
            ++failed;                                                           \
            fprintf(stderr, "%s:%d: expected %s\n", __FILE__, __LINE__, #cond); \
        }                                                                       \
    } while (0)

#endif /* BC_TEST_EXPECT_H */
