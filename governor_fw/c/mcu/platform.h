/* platform.h - what the golden runner needs from where it runs: text out, exit.
 * Target: semihosting (startup.c); host: stdio (host_platform.c). */
#ifndef GV_PLATFORM_H
#define GV_PLATFORM_H

void gv_puts(const char *s);
void gv_exit(int code);

#endif
