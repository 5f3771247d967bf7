/* host_platform.c - the golden runner on the build machine (stdio). */
#include <stdio.h>
#include <stdlib.h>

#include "platform.h"

void gv_puts(const char *s) { (void)fputs(s, stdout); }

void gv_exit(int code)
{
    (void)fflush(stdout);
    exit(code);
}
