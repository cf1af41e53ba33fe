/* Cost of a legacy-SSE load into an xmm register whose ymm upper half is
 * dirty, on this CPU. tract-linalg 0.23.10's int8 kernel for AVX2
 * (avx2_mmm_i32_8x8, i8 x i8 loop) loads each packed A column with the
 * non-VEX `movq xmm8, [rax]` and then widens it to ymm8 with VEX code, so
 * every k step mixes the two encodings. BENCHMARKS.md ("tract's int8
 * kernel on AVX2") uses these figures.
 *
 *   gcc -O2 -mavx2 tools/bench/floor/sse_avx_mix.c -o /tmp/mix && /tmp/mix
 *
 * Each variant runs the same chain: load 8 bytes, sign-extend to 16 x i16
 * in ymm8, add into ymm0. Only the load's encoding differs.
 */
#include <stdint.h>
#include <stdio.h>
#include <time.h>

static const long STEPS = 20000000;
enum { ROUNDS = 3 };

/* One loop of STEPS iterations; LOAD is the 8-byte load into xmm8. */
#define LOOP(LOAD)                                                         \
    __asm__ volatile(".intel_syntax noprefix\n"                            \
                     "vpxor ymm0, ymm0, ymm0\n"                            \
                     "mov rcx, %1\n"                                       \
                     "2:\n" LOAD                                           \
                     "vpmovsxbw ymm8, xmm8\n"                              \
                     "vpaddw ymm0, ymm0, ymm8\n"                           \
                     "dec rcx\n"                                           \
                     "jnz 2b\n"                                            \
                     "vzeroupper\n"                                        \
                     ".att_syntax\n" ::"r"(src), "r"(STEPS)                \
                     : "rcx", "xmm0", "xmm8", "memory")

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(void) {
    static const int8_t data[16] = {1, -2, 3, -4, 5, -6, 7, -8};
    const int8_t *src = data;
    const char *names[] = {"legacy SSE movq (as tract)", "VEX vmovq", "vzeroupper + legacy movq"};
    for (int round = 0; round < ROUNDS; round++) {
        for (int v = 0; v < 3; v++) {
            double t0 = now();
            if (v == 0) LOOP("movq xmm8, qword ptr [%0]\n");
            if (v == 1) LOOP("vmovq xmm8, qword ptr [%0]\n");
            if (v == 2) LOOP("vzeroupper\n movq xmm8, qword ptr [%0]\n");
            printf("%-28s %7.2f ns per step\n", names[v], (now() - t0) * 1e9 / (double)STEPS);
        }
    }
    return 0;
}
