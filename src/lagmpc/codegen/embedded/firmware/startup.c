/*
 * startup.c -- minimal Cortex-M4F / M7 start-up of lagmpc's firmware (QEMU mps2-an386 and
 * unicorn). Part of lagmpc.codegen.embedded; no vendor code.
 *
 * Vector table at 0 (initial SP, reset handler, fault handlers), FPU enabled through CPACR
 * before any floating-point instruction, .data copied from its load address, .bss zeroed, the
 * stack painted with STACK_PAINT so that stack_high_water() can report the deepest stack use.
 * Every loop runs over a linker-defined range (bounded by the image's sizes).
 */
#include <stdint.h>

#include "board.h"

extern uint32_t __data_load[], __data_start[], __data_end[];
extern uint32_t __bss_start[], __bss_end[];
extern uint32_t __stack_bottom[], __stack_top[];

int main(void);
void Reset_Handler(void);
void c_start(void);
void Default_Handler(void);

typedef union {
    void (*fn)(void);
    void *ptr;
} vector_t;

/* 16 system vectors are enough for this firmware (no peripheral interrupts). */
__attribute__((section(".vectors"), used)) const vector_t vector_table[16] = {
    {.ptr = __stack_top},     /* initial SP */
    {.fn = Reset_Handler},    /* reset */
    {.fn = Default_Handler},  /* NMI */
    {.fn = Default_Handler},  /* HardFault */
    {.fn = Default_Handler},  /* MemManage */
    {.fn = Default_Handler},  /* BusFault */
    {.fn = Default_Handler},  /* UsageFault (NOCP when the FPU is off) */
    {.ptr = 0},               /* reserved */
    {.ptr = 0},
    {.ptr = 0},
    {.ptr = 0},
    {.fn = Default_Handler},  /* SVCall */
    {.fn = Default_Handler},  /* DebugMonitor */
    {.ptr = 0},
    {.fn = Default_Handler},  /* PendSV */
    {.fn = Default_Handler},  /* SysTick */
};

/* The FPU is off at reset: enable CP10/CP11 (CPACR bits 20-23) in assembly, so that no
   compiler-generated VFP instruction can run before it, then continue in C. */
__attribute__((naked)) void Reset_Handler(void)
{
    __asm__ volatile(
        "ldr r0, =0xE000ED88\n"
        "ldr r1, [r0]\n"
        "orr r1, r1, #0x00F00000\n"
        "str r1, [r0]\n"
        "dsb\n"
        "isb\n"
        "b c_start\n"
        ".ltorg\n");
}

void c_start(void)
{
    uint32_t *src = __data_load, *dst = __data_start, *sp;
    while (dst < __data_end) *dst++ = *src++;
    for (dst = __bss_start; dst < __bss_end; ++dst) *dst = 0;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    /* paint from the bottom of the stack to 32 words below the current SP */
    for (dst = __stack_bottom; dst < sp - 32; ++dst) *dst = STACK_PAINT;
    sh_exit(main());
}

/* Bytes of stack ever used: the painted words still intact are counted from the bottom. */
uint32_t stack_high_water(void)
{
    const uint32_t *p = __stack_bottom;
    while (p < __stack_top && *p == STACK_PAINT) ++p;
    return (uint32_t)((const char *)__stack_top - (const char *)p);
}

uint32_t stack_size(void)
{
    return (uint32_t)((const char *)__stack_top - (const char *)__stack_bottom);
}

/* Any fault: report it over semihosting and stop with exit code 3. */
void Default_Handler(void)
{
    uint32_t icsr = SCB_ICSR, cfsr = SCB_CFSR;
    sh_puts("fault: ICSR=");
    sh_puthex(icsr);
    sh_puts(" CFSR=");
    sh_puthex(cfsr);
    sh_puts("\n");
    sh_exit(3);
}
