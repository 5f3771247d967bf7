/*
 * startup.c - bare-metal start of the golden runner on a Cortex-M under QEMU:
 * vector table, .data copy, .bss clear, FPU enable (when built with an FPU),
 * main(); text out and exit code through ARM semihosting (QEMU:
 * -semihosting-config enable=on,target=native).  No C library.
 */
#include <stddef.h>
#include <stdint.h>

#include "platform.h"

extern uint32_t __stack_top[];
extern uint32_t __data_load[];
extern uint32_t __data_start[];
extern uint32_t __data_end[];
extern uint32_t __bss_start[];
extern uint32_t __bss_end[];

int main(void);
void gv_reset(void);
void gv_fault(void);

typedef void (*gv_vector_t)(void);

__attribute__((section(".vectors"), used))
static const gv_vector_t gv_vectors[16] = {
    (gv_vector_t)(uintptr_t)__stack_top,    /* initial SP */
    gv_reset,                               /* reset */
    gv_fault, gv_fault, gv_fault, gv_fault, gv_fault,   /* NMI, HardFault, MemManage, BusFault, UsageFault */
    0, 0, 0, 0,
    gv_fault, gv_fault, 0, gv_fault, gv_fault,          /* SVC, DebugMon, -, PendSV, SysTick */
};

/* Semihosting call: operation in r0, parameter block in r1 (BKPT 0xAB on M-profile). */
static uint32_t semihost(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void gv_puts(const char *s) { (void)semihost(0x04u, s); }          /* SYS_WRITE0 */

void gv_exit(int code)
{
    uint32_t block[2] = {0x20026u, (uint32_t)code};                  /* ADP_Stopped_ApplicationExit */
    (void)semihost(0x20u, block);                                    /* SYS_EXIT_EXTENDED */
    for (;;) {
    }
}

/* mps2 boards: CMSDK APB TIMER0 (0x40000000), a 32-bit down-counter on the 25 MHz system clock,
 * started at the first call; returns the ticks counted since (modulo 2^32).  Under QEMU
 * -icount shift=N the clock is virtual, 2^N ns per instruction: instructions = ticks * 40 / 2^N. */
uint64_t gv_clock(void)
{
    volatile uint32_t *timer = (volatile uint32_t *)0x40000000u;   /* CTRL, VALUE, RELOAD */
    if ((timer[0] & 1u) == 0u) {
        timer[2] = 0xFFFFFFFFu;
        timer[1] = 0xFFFFFFFFu;
        timer[0] = 1u;
    }
    return (uint64_t)(0xFFFFFFFFu - timer[1]);
}

void gv_fault(void)
{
    gv_puts("FAIL fault exception\n");
    gv_exit(2);
}

/* The compiler may call these for struct copies; no C library is linked. */
void *memcpy(void *dst, const void *src, size_t n);
void *memset(void *dst, int c, size_t n);

void *memcpy(void *dst, const void *src, size_t n)
{
    uint8_t *d = dst;
    const uint8_t *s = src;
    while (n-- > 0u) {
        *d++ = *s++;
    }
    return dst;
}

void *memset(void *dst, int c, size_t n)
{
    uint8_t *d = dst;
    while (n-- > 0u) {
        *d++ = (uint8_t)c;
    }
    return dst;
}

void gv_reset(void)
{
    uint32_t *src = __data_load;
    uint32_t *dst = __data_start;
    while (dst < __data_end) {
        *dst++ = *src++;
    }
    for (dst = __bss_start; dst < __bss_end; dst++) {
        *dst = 0u;
    }
#if defined(__ARM_FP)
    /* CPACR: full access to CP10/CP11 (the FPU) before the first float instruction */
    *(volatile uint32_t *)0xE000ED88u |= (0xFu << 20);
    __asm__ volatile("dsb\n\tisb" ::: "memory");
#endif
    gv_exit(main());
}
