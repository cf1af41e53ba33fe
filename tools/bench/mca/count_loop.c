/* Check of the qemu instruction counter (tools/bench/arm_estimate.py
 * --verify-loop): argv[1] iterations of a 6-instruction loop body (4 ALU
 * instructions, subs, b.ne), so two runs differ by exactly 6 x the
 * difference of their iteration counts.
 *
 *   aarch64-linux-gnu-gcc -static -O1 -o /tmp/count_loop tools/bench/mca/count_loop.c
 *   qemu-aarch64-static -cpu cortex-a76 /tmp/count_loop 1000   # prints the sums and HWCAP's asimddp bit
 */
#include <stdio.h>
#include <stdlib.h>
#include <sys/auxv.h>

/* HWCAP bit of the dot-product instructions (Linux arm64). */
#define HWCAP_ASIMDDP_BIT 20

int main(int argc, char **argv) {
    long n = argc > 1 ? atol(argv[1]) : 1000;
    long a = 0, b = 0;
    if (n < 1) {
        return 2;
    }
    __asm__ volatile(
        "1:\n"
        "add %1, %1, #1\n"
        "add %2, %2, #3\n"
        "add %1, %1, %2\n"
        "eor %2, %2, %1\n"
        "subs %0, %0, #1\n"
        "b.ne 1b\n"
        : "+r"(n), "+r"(a), "+r"(b));
    unsigned long hw = getauxval(AT_HWCAP);
    printf("%ld %ld asimddp=%lu\n", a, b, (hw >> HWCAP_ASIMDDP_BIT) & 1);
    return 0;
}
