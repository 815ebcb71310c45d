/*
 * blockcount.c -- a native UC_HOOK_BLOCK callback for unicorn that counts executed Thumb-2
 * instructions exactly (lagmpc.codegen.embedded.emulator; the Python callback costs about
 * 1 us per block, this one a few ns). The unicorn entry points are passed in as function
 * pointers (the Python binding loads libunicorn itself), so this library links against
 * nothing; it is built with the system C compiler on first use.
 *
 * Counting: unicorn calls the hook when a translated block starts executing, with its
 * address and byte size. The block's instruction count is decoded once from its bytes (a
 * halfword whose top five bits are 0b11101, 0b11110 or 0b11111 starts a 32-bit instruction)
 * and cached in an open-addressing table; every execution adds it. A block is straight-line
 * code, so every instruction in it executes -- including those of an IT block whose
 * condition fails, which the core executes as no-ops (QEMU's counters count them too, and
 * unicorn's UC_HOOK_CODE does not). Per call (bc_begin .. read) the table also keeps the
 * executions of each block touched, the blocks entered other than by fall-through (taken
 * branches, calls, returns) and, with bc_install_reads, the 32-bit words read from a range
 * (flash), for the cycle model.
 *
 * Bounded: the table holds TABLE entries; past 3/4 full, blocks are decoded on every
 * execution without being cached (the count stays exact, the per-block profile is then
 * incomplete and flagged in `overflow`).
 */
#include <stddef.h>
#include <stdint.h>

typedef int (*mem_read_fn)(void *uc, uint64_t addr, void *buf, size_t n);
typedef int (*hook_add_fn)(void *uc, size_t *hh, int type, void *cb, void *ud, uint64_t begin,
                           uint64_t end, ...);

#define TABLE 65536u /* power of two */
#define CHUNK 1024u

typedef struct {
    uint64_t addr;
    uint64_t execs; /* executions in the current call */
    uint32_t size;
    uint32_t n;     /* instructions */
    uint32_t epoch; /* call in which execs was last reset */
    uint32_t used;
} entry_t;

typedef struct {
    uint64_t count;       /* instructions in the current call */
    uint64_t taken;       /* blocks entered other than by fall-through */
    uint64_t blocks;      /* block executions */
    uint64_t next;        /* end address of the previous block */
    uint64_t read_words;  /* 32-bit words read in the watched range */
    uint32_t epoch;
    uint32_t n_touched;   /* entries executed in the current call */
    uint32_t n_entries;
    uint32_t overflow;
    mem_read_fn mem_read;
    uint32_t touched[TABLE];
    entry_t table[TABLE];
} counter_t;

static uint32_t decode(void *uc, mem_read_fn mem_read, uint64_t addr, uint32_t size)
{
    uint8_t buf[CHUNK + 2];
    uint32_t pos = 0, n = 0;
    while (pos + 1u < size) {
        uint32_t len = size - pos < CHUNK ? size - pos : CHUNK, i = 0;
        if (mem_read(uc, addr + pos, buf, len) != 0) return n;
        while (i + 1u < len) {
            uint32_t hw = (uint32_t)buf[i] | ((uint32_t)buf[i + 1u] << 8), top = hw >> 11;
            i += (top == 0x1Du || top == 0x1Eu || top == 0x1Fu) ? 4u : 2u;
            ++n;
        }
        pos += i;
    }
    return n;
}

static void on_block(void *uc, uint64_t addr, uint32_t size, void *ud)
{
    counter_t *c = (counter_t *)ud;
    uint64_t h = ((addr >> 1) ^ ((uint64_t)size << 17)) * 0x9E3779B97F4A7C15ull;
    uint32_t k = (uint32_t)(h >> 48) & (TABLE - 1u), probes;
    entry_t *e = NULL;
    for (probes = 0; probes < TABLE; ++probes) {
        entry_t *t = &c->table[k];
        if (!t->used) {
            if (c->n_entries >= TABLE / 4u * 3u) break; /* full: count without caching */
            t->used = 1;
            t->addr = addr;
            t->size = size;
            t->n = decode(uc, c->mem_read, addr, size);
            t->epoch = c->epoch - 1u;
            ++c->n_entries;
            e = t;
            break;
        }
        if (t->addr == addr && t->size == size) {
            e = t;
            break;
        }
        k = (k + 1u) & (TABLE - 1u);
    }
    if (e == NULL) {
        c->overflow = 1;
        c->count += decode(uc, c->mem_read, addr, size);
    } else {
        if (e->epoch != c->epoch) {
            e->epoch = c->epoch;
            e->execs = 0;
            c->touched[c->n_touched++] = (uint32_t)(e - c->table);
        }
        e->execs += 1;
        c->count += e->n;
    }
    c->blocks += 1;
    if (addr != c->next) c->taken += 1;
    c->next = addr + size;
}

static void on_read(void *uc, int type, uint64_t addr, int size, int64_t value, void *ud)
{
    counter_t *c = (counter_t *)ud;
    (void)uc;
    (void)type;
    (void)addr;
    (void)value;
    c->read_words += (uint64_t)((size + 3) / 4);
}

size_t bc_sizeof(void) { return sizeof(counter_t); }
size_t bc_entry_size(void) { return sizeof(entry_t); }
size_t bc_touched_offset(void) { return offsetof(counter_t, touched); }
size_t bc_table_offset(void) { return offsetof(counter_t, table); }

/* Start a call at address start: zero the per-call counters. */
void bc_begin(counter_t *c, uint64_t start)
{
    c->count = 0;
    c->taken = 0;
    c->blocks = 0;
    c->read_words = 0;
    c->next = start;
    c->epoch += 1u;
    c->n_touched = 0;
}

/* Install the block hook on uc; c is caller-allocated (bc_sizeof bytes, zeroed). Returns the
   unicorn error code; *hh receives the hook handle. */
int bc_install(void *uc, void *hook_add, void *mem_read, int hook_block, counter_t *c,
               size_t *hh)
{
    c->mem_read = (mem_read_fn)mem_read;
    c->epoch = 1u;
    return ((hook_add_fn)hook_add)(uc, hh, hook_block, (void *)on_block, c, (uint64_t)1,
                                   (uint64_t)0);
}

/* Count the 32-bit words of data reads in [begin, end] (UC_HOOK_MEM_READ). */
int bc_install_reads(void *uc, void *hook_add, int hook_mem_read, uint64_t begin, uint64_t end,
                     counter_t *c, size_t *hh)
{
    return ((hook_add_fn)hook_add)(uc, hh, hook_mem_read, (void *)on_read, c, begin, end);
}
