/* host_platform.c - the golden runner on the build machine (stdio). */
#include <stdio.h>
#include <stdlib.h>

#include "platform.h"

void gv_puts(const char *s) { (void)fputs(s, stdout); }

uint64_t gv_clock(void) { return 0u; }

void gv_exit(int code)
{
    (void)fflush(stdout);
    exit(code);
}
