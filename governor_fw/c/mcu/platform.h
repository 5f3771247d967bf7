/* platform.h - what the golden runner needs from where it runs: text out, exit.
 * Target: semihosting (startup.c); host: stdio (host_platform.c). */
#ifndef GV_PLATFORM_H
#define GV_PLATFORM_H

#include <stdint.h>

void gv_puts(const char *s);
void gv_exit(int code);
/* A clock for instruction counts: target (mps2), the CMSDK timer's ticks (under QEMU -icount
 * shift=N: 2^N / 40 ticks per instruction, startup.c); host: 0 (no count). */
uint64_t gv_clock(void);

#endif
