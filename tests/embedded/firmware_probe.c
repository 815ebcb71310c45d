/* firmware_probe.c -- functions of known instruction count and class mix for the counting
   and cycle-model tests (tests/embedded/test_counting.py). Thumb-2, unified syntax. */
#include <stdint.h>

uint32_t count_loop(uint32_t n);
uint32_t it_loop(uint32_t n);
void mix(float *buf);

/* count_loop(n), n >= 1: 1 + 3 n + 2 instructions. */
__asm__(".syntax unified\n.thumb\n.text\n"
        ".global count_loop\n.type count_loop, %function\n.thumb_func\ncount_loop:\n"
        "    movs r1, #0\n"
        "1:  adds r1, r1, #1\n"
        "    subs r0, r0, #1\n"
        "    bne 1b\n"
        "    mov r0, r1\n"
        "    bx lr\n"
        ".size count_loop, .-count_loop\n");

/* it_loop(n), n >= 1: 1 + 6 n + 2 instructions; one of the two IT-conditional adds fails its
   condition in every iteration and still counts. Returns 2 n - 1 (the last iteration, with
   r0 = 1 < 2, adds 1). */
__asm__(".syntax unified\n.thumb\n.text\n"
        ".global it_loop\n.type it_loop, %function\n.thumb_func\nit_loop:\n"
        "    movs r1, #0\n"
        "1:  cmp r0, #2\n"
        "    ite lo\n"
        "    addlo r1, r1, #1\n"
        "    addhs r1, r1, #2\n"
        "    subs r0, r0, #1\n"
        "    bne 1b\n"
        "    mov r0, r1\n"
        "    bx lr\n"
        ".size it_loop, .-it_loop\n");

/* mix(buf): a known instruction mix for the cycle model (see the test for the sum). */
__asm__(".syntax unified\n.thumb\n.text\n"
        ".global mix\n.type mix, %function\n.thumb_func\nmix:\n"
        "    push {r4, r5}\n"
        "    vldr s0, [r0]\n"
        "    vldr s1, [r0, #4]\n"
        "    vadd.f32 s2, s0, s1\n"
        "    vmul.f32 s3, s0, s1\n"
        "    vdiv.f32 s4, s0, s1\n"
        "    vsqrt.f32 s5, s0\n"
        "    vmla.f32 s2, s0, s1\n"
        "    movs r4, #7\n"
        "    movs r5, #2\n"
        "    sdiv r4, r4, r5\n"
        "    mul r4, r4, r5\n"
        "    str r4, [r0, #8]\n"
        "    vstr s2, [r0, #12]\n"
        "    b 2f\n"
        "    nop\n"
        "2:  pop {r4, r5}\n"
        "    bx lr\n"
        ".size mix, .-mix\n");

float probe_buf[4] = {2.0f, 4.0f, 0.0f, 0.0f};

int main(void)
{
    /* not run under unicorn (the host stops at main); keeps the functions linked */
    mix(probe_buf);
    return (int)(count_loop(1u) + it_loop(1u));
}
