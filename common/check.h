// Programmer-error checks that stay on in Release builds.
#pragma once

#include <cstdio>
#include <cstdlib>

#define ELBOWCAL_CHECK(cond)                                                        \
  do {                                                                              \
    if (!(cond)) {                                                                  \
      std::fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                 \
    }                                                                               \
  } while (0)
