/* Throughput of one AVX2 vpmaddwd + vpaddd pair on this CPU: the floor of
 * the int8 MNN tile (core/src/matching/avx2_x86.rs), which issues
 * dim / 2 / 8 of them per score on 256-bit vectors.
 *
 *   gcc -O2 -mavx2 tools/bench/floor/madd_throughput.c -o /tmp/madd && /tmp/madd
 *
 * Twelve independent accumulator chains, so latency is hidden and the
 * figure is the issue rate. BENCHMARKS.md turns it into the MNN floor.
 */
#include <immintrin.h>
#include <stdio.h>
#include <time.h>

enum { CHAINS = 12 };
static const long ROUNDS = 200000000;

int main(void) {
    __m256i acc[CHAINS];
    const __m256i c = _mm256_set1_epi16(5);
    for (int i = 0; i < CHAINS; i++) acc[i] = _mm256_set1_epi32(i);
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long k = 0; k < ROUNDS; k++) {
#pragma GCC unroll 12
        for (int i = 0; i < CHAINS; i++)
            acc[i] = _mm256_add_epi32(acc[i], _mm256_madd_epi16(acc[i], c));
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double s = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    int sum = 0;
    for (int i = 0; i < CHAINS; i++) sum += _mm256_extract_epi32(acc[i], 0);
    double pairs = (double)ROUNDS * CHAINS;
    printf("vpmaddwd+vpaddd (ymm): %.3f ns each, %.2f G/s on one core (checksum %d)\n",
           s * 1e9 / pairs, pairs / s / 1e9, sum);
    return 0;
}
