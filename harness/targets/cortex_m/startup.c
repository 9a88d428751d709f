/* startup.c: the smallest Cortex-M start for the harness on QEMU, with semihosting.
 *
 * The vector table, .data copied and .bss zeroed, the FPU enabled where there is one,
 * newlib's semihosting handles opened, the command line read from the host
 * (SYS_GET_CMDLINE: QEMU's -semihosting-config arg=...), then main; its return value is
 * the exit status QEMU returns. A fault exits with status 99.
 */
#include <stdlib.h>
#include <string.h>

extern unsigned long _sidata[], _sdata[], _edata[], _sbss[], _ebss[], _estack[];
extern void initialise_monitor_handles(void);
extern int main(int argc, char **argv);
void Reset_Handler(void);
void Fault_Handler(void);

__attribute__((section(".vectors"), used)) static void (*const vectors[16])(void) = {
    (void (*)(void))_estack, Reset_Handler, Fault_Handler, Fault_Handler, Fault_Handler, Fault_Handler,
    Fault_Handler, 0, 0, 0, 0, Fault_Handler, Fault_Handler, 0, Fault_Handler, Fault_Handler};

#define SYS_GET_CMDLINE 0x15
#define MAX_ARGS 8

static int semihost(int op, void *arg)
{
    register int r0 __asm("r0") = op;
    register void *r1 __asm("r1") = arg;
    __asm volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

static char cmdline[512];
static char *args[MAX_ARGS + 1];

static int read_args(void)
{
    struct {
        char *buf;
        int len;
    } block = {cmdline, (int)sizeof cmdline - 1};
    int argc = 0;
    char *p = cmdline;
    if (semihost(SYS_GET_CMDLINE, &block) != 0) {
        return 0;
    }
    cmdline[block.len] = '\0';
    while (*p && argc < MAX_ARGS) {
        while (*p == ' ') {
            *p++ = '\0';
        }
        if (*p) {
            args[argc++] = p;
        }
        while (*p && *p != ' ') {
            ++p;
        }
    }
    args[argc] = 0;
    return argc;
}

void Reset_Handler(void)
{
    int argc;
    memcpy(_sdata, _sidata, (size_t)((char *)_edata - (char *)_sdata));
    memset(_sbss, 0, (size_t)((char *)_ebss - (char *)_sbss));
#if defined(__ARM_FP)
    *(volatile unsigned long *)0xE000ED88 |= 0xFUL << 20; /* CPACR: full access to CP10, CP11 */
    __asm volatile("dsb\n\tisb");
#endif
    initialise_monitor_handles();
    argc = read_args();
    exit(main(argc, args));
}

void Fault_Handler(void)
{
    exit(99);
}
