/* Force-included into every translation unit of the Linux FMU binaries
 * (fmus.cmake): binds the libm functions whose default symbol version is
 * newer than GLIBC_2.17 to their original versions (x86_64: GLIBC_2.2.5;
 * aarch64, whose glibc starts at 2.17: GLIBC_2.17), so that the .so loads on
 * older distributions. Same functions, same results (glibc kept the old entry
 * points for compatibility). */
#ifndef NTSMC_GLIBC_COMPAT_H
#define NTSMC_GLIBC_COMPAT_H

#include <limits.h> /* defines __GLIBC__ on glibc */

#if defined(__linux__) && defined(__x86_64__) && defined(__GLIBC__)
__asm__(".symver exp,exp@GLIBC_2.2.5");
__asm__(".symver log,log@GLIBC_2.2.5");
__asm__(".symver pow,pow@GLIBC_2.2.5");
#elif defined(__linux__) && defined(__aarch64__) && defined(__GLIBC__)
__asm__(".symver exp,exp@GLIBC_2.17");
__asm__(".symver log,log@GLIBC_2.17");
__asm__(".symver pow,pow@GLIBC_2.17");
#endif

#endif
