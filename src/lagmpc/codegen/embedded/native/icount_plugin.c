/*
 * icount_plugin.c -- an instruction-counting TCG plugin for qemu-system-arm (plugin API
 * version 1, QEMU 7.x), part of lagmpc.codegen.embedded (the QEMU cross-check of the PIL
 * firmware's counts); built with the system C compiler on first use.
 *
 * Debian ships no qemu-plugin.h, so the few API entry points used are declared below from
 * the documented API (docs/devel/tcg-plugins.rst; the symbols are exported by
 * /usr/bin/qemu-system-arm, see `nm -D`). Counting: every translated block adds its
 * instruction count to a counter when it starts (mode=tb) or every instruction adds 1
 * (mode=insn, robust to blocks left early). Two marker addresses (begin=, end=, hex) are
 * given; at each execution of the block that starts at `end`, the instructions since the
 * last `begin` are written as one decimal line to file descriptor outfd= (default 2).
 *
 *   qemu-system-arm ... -plugin ./libicount.so,mode=insn,begin=0x1234,end=0x1240,outfd=3
 *
 * mode=insn (used by lagmpc) adds 1 per executed instruction; mode=tb adds a block's size
 * when it starts and over-counts blocks left early (an exception, a semihosting call).
 */
#include <inttypes.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* ---- the plugin API, version 1 (declarations of the documented interface) ---- */
typedef uint64_t qemu_plugin_id_t;
struct qemu_plugin_tb;
struct qemu_plugin_insn;
typedef struct {
    const char *target_name;
    struct {
        int min, cur;
    } version;
    bool system_emulation;
    /* (a union with the vCPU counts follows; not read here) */
} plugin_info_prefix;
enum { CB_NO_REGS = 0 };
enum { INLINE_ADD_U64 = 0 };
typedef void (*tb_trans_cb)(qemu_plugin_id_t, struct qemu_plugin_tb *);
typedef void (*vcpu_udata_cb)(unsigned int, void *);
typedef void (*udata_cb)(qemu_plugin_id_t, void *);
void qemu_plugin_register_vcpu_tb_trans_cb(qemu_plugin_id_t, tb_trans_cb);
void qemu_plugin_register_vcpu_tb_exec_cb(struct qemu_plugin_tb *, vcpu_udata_cb, int, void *);
void qemu_plugin_register_vcpu_tb_exec_inline(struct qemu_plugin_tb *, int, void *, uint64_t);
void qemu_plugin_register_vcpu_insn_exec_inline(struct qemu_plugin_insn *, int, void *,
                                                uint64_t);
void qemu_plugin_register_atexit_cb(qemu_plugin_id_t, udata_cb, void *);
size_t qemu_plugin_tb_n_insns(const struct qemu_plugin_tb *);
uint64_t qemu_plugin_tb_vaddr(const struct qemu_plugin_tb *);
struct qemu_plugin_insn *qemu_plugin_tb_get_insn(const struct qemu_plugin_tb *, size_t);
#define EXPORT __attribute__((visibility("default")))
EXPORT int qemu_plugin_version = 1;
/* ------------------------------------------------------------------------------ */

static uint64_t count;       /* instructions executed so far (one vCPU) */
static uint64_t at_begin;    /* count at the last begin marker */
static uint64_t mark_begin = UINT64_MAX, mark_end = UINT64_MAX;
static int per_insn;
static int outfd = 2;
static uint64_t n_marks;

static void on_begin(unsigned int vcpu, void *u)
{
    (void)vcpu;
    (void)u;
    at_begin = count;
}

static void on_end(unsigned int vcpu, void *u)
{
    char line[32];
    int n;
    (void)vcpu;
    (void)u;
    n = snprintf(line, sizeof line, "%" PRIu64 "\n", count - at_begin);
    if (write(outfd, line, (size_t)n) != n) _exit(99);
    ++n_marks;
}

static void on_trans(qemu_plugin_id_t id, struct qemu_plugin_tb *tb)
{
    size_t i, n = qemu_plugin_tb_n_insns(tb);
    uint64_t pc = qemu_plugin_tb_vaddr(tb);
    (void)id;
    /* the counter first, then the marker callback: a marker sees its own block counted */
    if (per_insn) {
        for (i = 0; i < n; ++i)
            qemu_plugin_register_vcpu_insn_exec_inline(qemu_plugin_tb_get_insn(tb, i),
                                                       INLINE_ADD_U64, &count, 1);
    } else {
        qemu_plugin_register_vcpu_tb_exec_inline(tb, INLINE_ADD_U64, &count, n);
    }
    if (pc == mark_begin) qemu_plugin_register_vcpu_tb_exec_cb(tb, on_begin, CB_NO_REGS, NULL);
    if (pc == mark_end) qemu_plugin_register_vcpu_tb_exec_cb(tb, on_end, CB_NO_REGS, NULL);
}

static void on_exit_(qemu_plugin_id_t id, void *u)
{
    char line[96];
    int n;
    (void)id;
    (void)u;
    n = snprintf(line, sizeof line, "# total %" PRIu64 " instructions, %" PRIu64 " marks\n",
                 count, n_marks);
    if (write(2, line, (size_t)n) != n) _exit(99);
}

EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const plugin_info_prefix *info,
                               int argc, char **argv);
EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const plugin_info_prefix *info,
                               int argc, char **argv)
{
    int i;
    (void)info;
    for (i = 0; i < argc; ++i) {
        const char *a = argv[i];
        if (strncmp(a, "begin=", 6) == 0) mark_begin = strtoull(a + 6, NULL, 0) & ~1ull;
        else if (strncmp(a, "end=", 4) == 0) mark_end = strtoull(a + 4, NULL, 0) & ~1ull;
        else if (strncmp(a, "outfd=", 6) == 0) outfd = atoi(a + 6);
        else if (strcmp(a, "mode=insn") == 0) per_insn = 1;
        else if (strcmp(a, "mode=tb") == 0) per_insn = 0;
        else {
            fprintf(stderr, "icount plugin: unknown argument %s\n", a);
            return 1;
        }
    }
    qemu_plugin_register_vcpu_tb_trans_cb(id, on_trans);
    qemu_plugin_register_atexit_cb(id, on_exit_, NULL);
    return 0;
}
