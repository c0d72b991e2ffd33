// SPDX-License-Identifier: MIT
#pragma once
// What the fuzz targets share: a property that must hold for every input, checked even in
// a release build (an abort is what libFuzzer records as a crash and minimizes).

#include <cstdio>
#include <cstdlib>

#define PG_FUZZ_CHECK(condition, what)                                                   \
    do {                                                                                 \
        if (!(condition)) {                                                              \
            std::fprintf(stderr, "fuzz property violated: %s (%s)\n", what, #condition); \
            std::abort();                                                                \
        }                                                                                \
    } while (0)
