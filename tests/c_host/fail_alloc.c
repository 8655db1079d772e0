/*
 * Allocation-failure injection for tests/test_native_alloc_failures.py: an LD_PRELOAD
 * interposer of malloc, calloc and realloc that fails ONE allocation made from one shared
 * object, the FMU's binary, and lets every other allocation (the host's, libc's, Python's)
 * through.
 *
 *   FAIL_ALLOC_IN=SUBSTRING   the binary: an allocation counts when the code that called
 *                             malloc/calloc/realloc lies in an object whose path contains it
 *   FAIL_ALLOC_AT=N           fail the N-th counted allocation (1-based; 0 or unset: none)
 *   FAIL_ALLOC_REPORT=PATH    at exit, write "index offset" for every counted allocation,
 *                             offset = caller address - the object's base (its call site)
 *
 * A failed allocation returns NULL with errno = ENOMEM, as a real one does.  While dlsym
 * resolves the real functions (it may allocate itself), allocations come from a static
 * bootstrap buffer and are never freed.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_RECORDS 65536
#define BOOT_SIZE 65536

static void *(*real_malloc)(size_t);
static void *(*real_calloc)(size_t, size_t);
static void *(*real_realloc)(void *, size_t);
static void (*real_free)(void *);

static char boot[BOOT_SIZE];
static size_t boot_used;
static int resolving;

static const char *target;
static long fail_at;
static long counted;
static uintptr_t sites[MAX_RECORDS];
static __thread int inside;  /* dladdr may allocate: never count our own calls */

static void resolve(void) {
    if (real_malloc || resolving) return;
    resolving = 1;
    real_malloc = (void *(*)(size_t))dlsym(RTLD_NEXT, "malloc");
    real_calloc = (void *(*)(size_t, size_t))dlsym(RTLD_NEXT, "calloc");
    real_realloc = (void *(*)(void *, size_t))dlsym(RTLD_NEXT, "realloc");
    real_free = (void (*)(void *))dlsym(RTLD_NEXT, "free");
    target = getenv("FAIL_ALLOC_IN");
    const char *at = getenv("FAIL_ALLOC_AT");
    fail_at = at ? strtol(at, NULL, 10) : 0;
    resolving = 0;
}

static void *boot_alloc(size_t n) {
    size_t need = (n + 15) & ~(size_t)15;
    if (boot_used + need > BOOT_SIZE) return NULL;
    void *p = boot + boot_used;
    boot_used += need;
    return p;
}

static int from_boot(const void *p) {
    return (const char *)p >= boot && (const char *)p < boot + BOOT_SIZE;
}

/* 1 when this allocation, called from `caller`, is the one to fail. */
static int should_fail(void *caller) {
    if (!target || inside) return 0;
    inside = 1;
    Dl_info info;
    int ours = dladdr(caller, &info) && info.dli_fname && strstr(info.dli_fname, target);
    inside = 0;
    if (!ours) return 0;
    long index = __atomic_add_fetch(&counted, 1, __ATOMIC_SEQ_CST);
    if (index <= MAX_RECORDS) sites[index - 1] = (uintptr_t)caller - (uintptr_t)info.dli_fbase;
    return index == fail_at;
}

void *malloc(size_t n) {
    resolve();
    if (!real_malloc) return boot_alloc(n);
    if (should_fail(__builtin_return_address(0))) {
        errno = ENOMEM;
        return NULL;
    }
    return real_malloc(n);
}

void *calloc(size_t m, size_t n) {
    resolve();
    if (!real_calloc) {
        void *p = n && m > SIZE_MAX / n ? NULL : boot_alloc(m * n);
        if (p) memset(p, 0, m * n);
        return p;
    }
    if (should_fail(__builtin_return_address(0))) {
        errno = ENOMEM;
        return NULL;
    }
    return real_calloc(m, n);
}

void *realloc(void *p, size_t n) {
    resolve();
    if (!real_realloc || from_boot(p)) {
        void *q = real_malloc ? real_malloc(n) : boot_alloc(n);
        size_t room = p ? (size_t)(boot + BOOT_SIZE - (char *)p) : 0;  /* what the old block can hold */
        if (q && p) memcpy(q, p, n < room ? n : room);
        return q;
    }
    if (should_fail(__builtin_return_address(0))) {
        errno = ENOMEM;
        return NULL;
    }
    return real_realloc(p, n);
}

void free(void *p) {
    if (!p || from_boot(p)) return;
    resolve();
    if (real_free) real_free(p);
}

__attribute__((destructor)) static void report(void) {
    const char *path = getenv("FAIL_ALLOC_REPORT");
    if (!path) return;
    FILE *f = fopen(path, "w");
    if (!f) return;
    long n = counted < MAX_RECORDS ? counted : MAX_RECORDS;
    for (long i = 0; i < n; i++) fprintf(f, "%ld %lu\n", i + 1, (unsigned long)sites[i]);
    fclose(f);
}
