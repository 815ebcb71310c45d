/*
 * board.h -- registers and semihosting helpers of lagmpc's bare-metal firmware (Cortex-M4F /
 * M7; QEMU mps2-an386 and unicorn). Part of lagmpc.codegen.embedded; no vendor code.
 *
 * Semihosting calls stop the core with BKPT 0xAB; they work under a debugger or QEMU's
 * -semihosting and nowhere else (on a board without a debugger attached the core faults).
 * The PIL host (unicorn) never executes them: it calls the step directly.
 */
#ifndef BOARD_H
#define BOARD_H

#include <stddef.h>
#include <stdint.h>

#define REG32(a) (*(volatile uint32_t *)(a))
#define SYST_CSR REG32(0xE000E010u)
#define SYST_RVR REG32(0xE000E014u)
#define SYST_CVR REG32(0xE000E018u)
#define SCB_ICSR REG32(0xE000ED04u)
#define SCB_CFSR REG32(0xE000ED28u)
#define SCB_CPACR REG32(0xE000ED88u)

#define STACK_PAINT 0xC5C5C5C5u

/* Semihosting (ARM "Angel" interface): BKPT 0xAB with the operation in r0, its argument
   (usually a pointer to a parameter block) in r1, the result in r0. */
#define SYS_OPEN 0x01
#define SYS_CLOSE 0x02
#define SYS_WRITE0 0x04
#define SYS_WRITE 0x05
#define SYS_READ 0x06
#define SYS_CLOCK 0x10
#define SYS_ELAPSED 0x30
#define SYS_EXIT 0x18
#define SYS_EXIT_EXTENDED 0x20

static inline uint32_t sh_call(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

static inline void sh_puts(const char *s) { (void)sh_call(SYS_WRITE0, s); }

static inline void sh_puthex(uint32_t v)
{
    char b[11];
    int i;
    b[0] = '0';
    b[1] = 'x';
    for (i = 0; i < 8; ++i) b[2 + i] = "0123456789abcdef"[(v >> (28 - 4 * i)) & 0xFu];
    b[10] = 0;
    sh_puts(b);
}

/* Host file i/o: mode 0 "r", 1 "rb", 4 "w", 5 "wb" (SYS_OPEN modes). Returns a handle or
   -1. Reads/writes return the number of bytes NOT transferred (0 = all). */
static inline int sh_open(const char *path, uint32_t mode)
{
    uint32_t blk[3];
    size_t n = 0;
    while (path[n]) ++n;
    blk[0] = (uint32_t)(uintptr_t)path;
    blk[1] = mode;
    blk[2] = (uint32_t)n;
    return (int)sh_call(SYS_OPEN, blk);
}

static inline uint32_t sh_read(int fd, void *buf, uint32_t n)
{
    uint32_t blk[3];
    blk[0] = (uint32_t)fd;
    blk[1] = (uint32_t)(uintptr_t)buf;
    blk[2] = n;
    return sh_call(SYS_READ, blk);
}

static inline uint32_t sh_write(int fd, const void *buf, uint32_t n)
{
    uint32_t blk[3];
    blk[0] = (uint32_t)fd;
    blk[1] = (uint32_t)(uintptr_t)buf;
    blk[2] = n;
    return sh_call(SYS_WRITE, blk);
}

/* Exit with a status code (SYS_EXIT_EXTENDED: reason ApplicationExit, subcode = code). */
static inline __attribute__((noreturn)) void sh_exit(int code)
{
    uint32_t blk[2];
    blk[0] = 0x20026u; /* ADP_Stopped_ApplicationExit */
    blk[1] = (uint32_t)code;
    (void)sh_call(SYS_EXIT_EXTENDED, blk);
    for (;;) {
    }
}

/* SysTick as a free-running 24-bit down counter from the processor clock. */
static inline void systick_start(void)
{
    SYST_CSR = 0;
    SYST_RVR = 0x00FFFFFFu;
    SYST_CVR = 0;
    SYST_CSR = 5u; /* ENABLE | CLKSOURCE = processor clock, no interrupt */
}

static inline uint32_t systick_now(void) { return SYST_CVR; }

/* Elapsed ticks from a to b (down counter, modulo 2^24). */
static inline uint32_t systick_delta(uint32_t a, uint32_t b) { return (a - b) & 0x00FFFFFFu; }

uint32_t stack_high_water(void);
uint32_t stack_size(void);

/* Markers for QEMU's instruction-counting plugin: separate, never-inlined functions with
   different bodies (so that identical-code folding cannot merge them), each starting a
   translation block. */
void pil_mark_begin(void);
void pil_mark_end(void);

#endif
