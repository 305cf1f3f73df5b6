/* one_cpu.c: LD_PRELOAD shim for benchmarks/peers.py's "libcosim native, sequential".
 *
 * libcosim's fixed-step algorithm runs every slave's step on a thread pool of
 * std::thread::hardware_concurrency() - 1 worker threads (1 on the benchmark's
 * 2 cores), and libcosimc has no option to change that.  With this shim the
 * process sees one CPU (get_nprocs, sysconf(_SC_NPROCESSORS_*)): the pool has no
 * worker and libcosim steps every slave on its own thread, in order.  The
 * FMUs, the master algorithm and the results are the same; what is left out is
 * the pool's hand-offs (two futex wake-ups and context switches per slave per
 * step), whose CPU cost depends on how loaded the machine is (benchmarks/README.md,
 * "libcosim's own time").  Only the child running libcosim is preloaded.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <unistd.h>

int get_nprocs(void) { return 1; }
int get_nprocs_conf(void) { return 1; }

long sysconf(int name)
{
    static long (*real)(int);
    if (name == _SC_NPROCESSORS_ONLN || name == _SC_NPROCESSORS_CONF) return 1;
    if (real == NULL) real = (long (*)(int))dlsym(RTLD_NEXT, "sysconf");
    return real ? real(name) : -1;
}
