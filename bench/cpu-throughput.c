/* cpu-throughput.c - what the AVX-512 contact kernel's instructions cost on this CPU, for the
 * profile in docs/performance.md (the VM has no hardware counters). Built and run by
 * bench/cpu-throughput. Each figure is a loop of the instruction alone: twelve independent
 * chains for throughput, one chain for latency, timed against the core clock, which is measured
 * first from a chain of dependent integer adds (one cycle each on every x86-64 core). A
 * benchmark: it asserts nothing. */
#include <stdio.h>
#include <time.h>

#define N 50000000L

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* twelve independent instances of OP on zmm0-11 with zmm20 as the other operand */
#define Z12(op)                                                                                    \
    op " %%zmm20,%%zmm0,%%zmm0\n" op " %%zmm20,%%zmm1,%%zmm1\n" op " %%zmm20,%%zmm2,%%zmm2\n" op   \
       " %%zmm20,%%zmm3,%%zmm3\n" op " %%zmm20,%%zmm4,%%zmm4\n" op " %%zmm20,%%zmm5,%%zmm5\n" op   \
       " %%zmm20,%%zmm6,%%zmm6\n" op " %%zmm20,%%zmm7,%%zmm7\n" op " %%zmm20,%%zmm8,%%zmm8\n" op   \
       " %%zmm20,%%zmm9,%%zmm9\n" op " %%zmm20,%%zmm10,%%zmm10\n" op " %%zmm20,%%zmm11,%%zmm11\n"
/* the same, unary (source zmm20) */
#define U12(op)                                                                                    \
    op " %%zmm20,%%zmm0\n" op " %%zmm20,%%zmm1\n" op " %%zmm20,%%zmm2\n" op " %%zmm20,%%zmm3\n" op \
       " %%zmm20,%%zmm4\n" op " %%zmm20,%%zmm5\n" op " %%zmm20,%%zmm6\n" op " %%zmm20,%%zmm7\n" op \
       " %%zmm20,%%zmm8\n" op " %%zmm20,%%zmm9\n" op " %%zmm20,%%zmm10\n" op " %%zmm20,%%zmm11\n"
#define MIX12                                                                                      \
    "vaddpd %%zmm20,%%zmm0,%%zmm0\n vmulpd %%zmm20,%%zmm1,%%zmm1\n"                                \
    "vaddpd %%zmm20,%%zmm2,%%zmm2\n vmulpd %%zmm20,%%zmm3,%%zmm3\n"                                \
    "vaddpd %%zmm20,%%zmm4,%%zmm4\n vmulpd %%zmm20,%%zmm5,%%zmm5\n"                                \
    "vaddpd %%zmm20,%%zmm6,%%zmm6\n vmulpd %%zmm20,%%zmm7,%%zmm7\n"                                \
    "vaddpd %%zmm20,%%zmm8,%%zmm8\n vmulpd %%zmm20,%%zmm9,%%zmm9\n"                                \
    "vaddpd %%zmm20,%%zmm10,%%zmm10\n vmulpd %%zmm20,%%zmm11,%%zmm11\n"

#define CLOBBER                                                                                    \
    "xmm0", "xmm1", "xmm2", "xmm3", "xmm4", "xmm5", "xmm6", "xmm7", "xmm8", "xmm9", "xmm10",       \
        "xmm11", "xmm20", "cc"

static double ghz;

static void report(const char *what, double seconds, long count)
{
    const double ns = seconds / (double)count * 1e9;
    printf("| %s | %.3f | %.2f |\n", what, ns, ns * ghz);
}

/* one: 1.0 in every lane, so that no value leaves the normal range */
#define THROUGHPUT(what, body)                                                                     \
    do {                                                                                           \
        long n_it = N;                                                                             \
        const double t_it = now();                                                                 \
        __asm__ volatile("vbroadcastsd %1,%%zmm20\n"                                               \
                         "vmovapd %%zmm20,%%zmm0\n vmovapd %%zmm20,%%zmm1\n"                       \
                         "vmovapd %%zmm20,%%zmm2\n vmovapd %%zmm20,%%zmm3\n"                       \
                         "vmovapd %%zmm20,%%zmm4\n vmovapd %%zmm20,%%zmm5\n"                       \
                         "vmovapd %%zmm20,%%zmm6\n vmovapd %%zmm20,%%zmm7\n"                       \
                         "vmovapd %%zmm20,%%zmm8\n vmovapd %%zmm20,%%zmm9\n"                       \
                         "vmovapd %%zmm20,%%zmm10\n vmovapd %%zmm20,%%zmm11\n"                     \
                         "1:\n" body "dec %0\n jnz 1b\n"                                           \
                         : "+r"(n_it)                                                              \
                         : "m"(one)                                                                \
                         : CLOBBER);                                                               \
        report(what, now() - t_it, 12 * N);                                                        \
    } while (0)

#define LATENCY(what, insn)                                                                        \
    do {                                                                                           \
        long n_it = N;                                                                             \
        const double t_it = now();                                                                 \
        __asm__ volatile("vbroadcastsd %1,%%zmm20\n vmovapd %%zmm20,%%zmm0\n"                      \
                         "1:\n" insn "\n" insn "\n dec %0\n jnz 1b\n"                              \
                         : "+r"(n_it)                                                              \
                         : "m"(one)                                                                \
                         : CLOBBER);                                                               \
        report(what, now() - t_it, 2 * N);                                                         \
    } while (0)

int main(void)
{
    const double one = 1.0;
    long n = 4 * N, x = 0;
    const double t0 = now();
    __asm__ volatile("1:\n add $1,%1\n add $1,%1\n add $1,%1\n add $1,%1\n sub $4,%0\n jnz 1b\n"
                     : "+r"(n), "+r"(x)
                     :
                     : "cc");
    ghz = (double)(4 * N) / (now() - t0) * 1e-9;
    printf("core clock: %.2f GHz (dependent integer adds)\n\n", ghz);
    printf("| instruction (zmm, 8 doubles) | ns | cycles |\n|---|---|---|\n");
    THROUGHPUT("vaddpd, throughput", Z12("vaddpd"));
    THROUGHPUT("vmulpd, throughput", Z12("vmulpd"));
    THROUGHPUT("vaddpd and vmulpd alternating, throughput", MIX12);
    THROUGHPUT("vshuff64x2, throughput", Z12("vshuff64x2 $0x88,"));
    THROUGHPUT("vunpcklpd, throughput", Z12("vunpcklpd"));
    THROUGHPUT("vdivpd, throughput", Z12("vdivpd"));
    THROUGHPUT("vsqrtpd, throughput", U12("vsqrtpd"));
    {
        /* 64-byte loads and stores within L1 (a 4 kB buffer), twelve per iteration */
        static double buf[512] __attribute__((aligned(64)));
        long m = N;
        double t1 = now();
        __asm__ volatile(
            "1:\n"
            "vmovapd 0(%1),%%zmm0\n vmovapd 64(%1),%%zmm1\n vmovapd 128(%1),%%zmm2\n"
            "vmovapd 192(%1),%%zmm3\n vmovapd 256(%1),%%zmm4\n vmovapd 320(%1),%%zmm5\n"
            "vmovapd 384(%1),%%zmm6\n vmovapd 448(%1),%%zmm7\n vmovapd 512(%1),%%zmm8\n"
            "vmovapd 576(%1),%%zmm9\n vmovapd 640(%1),%%zmm10\n vmovapd 704(%1),%%zmm11\n"
            "dec %0\n jnz 1b\n"
            : "+r"(m)
            : "r"(buf)
            : CLOBBER, "memory");
        report("64-byte load (L1), throughput", now() - t1, 12 * N);
        m = N;
        t1 = now();
        __asm__ volatile(
            "vbroadcastsd %2,%%zmm20\n"
            "1:\n"
            "vmovapd %%zmm20,0(%1)\n vmovapd %%zmm20,64(%1)\n vmovapd %%zmm20,128(%1)\n"
            "vmovapd %%zmm20,192(%1)\n vmovapd %%zmm20,256(%1)\n vmovapd %%zmm20,320(%1)\n"
            "vmovapd %%zmm20,384(%1)\n vmovapd %%zmm20,448(%1)\n vmovapd %%zmm20,512(%1)\n"
            "vmovapd %%zmm20,576(%1)\n vmovapd %%zmm20,640(%1)\n vmovapd %%zmm20,704(%1)\n"
            "dec %0\n jnz 1b\n"
            : "+r"(m)
            : "r"(buf), "m"(one)
            : CLOBBER, "memory");
        report("64-byte store (L1), throughput", now() - t1, 12 * N);
    }
    LATENCY("vaddpd, latency", "vaddpd %%zmm20,%%zmm0,%%zmm0");
    LATENCY("vmulpd, latency", "vmulpd %%zmm20,%%zmm0,%%zmm0");
    LATENCY("vdivpd, latency", "vdivpd %%zmm20,%%zmm0,%%zmm0");
    LATENCY("vsqrtpd, latency", "vsqrtpd %%zmm0,%%zmm0");
    LATENCY("vshuff64x2, latency", "vshuff64x2 $0x88,%%zmm0,%%zmm0,%%zmm0");
    return (int)(x & 0);
}
