// Kernels called once per contact or body per step, from loops the compiler otherwise leaves
// them out of.
#pragma once
#if defined(__GNUC__)
#define DRUMMIX_HOT_INLINE inline __attribute__((always_inline))
#else
#define DRUMMIX_HOT_INLINE inline
#endif
