/* Startup of the PIL harness on the MPS2 AN386 (Cortex-M4F): vector table, reset handler, fault handler.
 *
 * The reset handler enables the FPU (CP10/CP11 full access) before any floating-point instruction, copies
 * .data from its load address, clears .bss, opens the semihosting standard streams (newlib rdimon) and
 * leaves through exit(), which reports the status to QEMU over semihosting. */
#include <stdint.h>
#include <stdlib.h>

extern uint32_t __data_load__[], __data_start__[], __data_end__[], __bss_start__[], __bss_end__[];
extern uint32_t __stack_top__[];
extern void initialise_monitor_handles(void);
extern int main(void);

void pil_reset_handler(void);
void pil_fault_handler(void);

#define PIL_CPACR (*(volatile uint32_t *)0xE000ED88u)

void pil_reset_handler(void)
{
    uint32_t *src = __data_load__;
    uint32_t *dst = __data_start__;
    PIL_CPACR |= (0xFu << 20); /* CP10, CP11: full access */
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    while (dst < __data_end__) {
        *dst++ = *src++;
    }
    for (dst = __bss_start__; dst < __bss_end__; ++dst) {
        *dst = 0u;
    }
    initialise_monitor_handles();
    exit(main());
}

/* -nostartfiles drops crti/crtn; newlib's exit() still runs the (empty) .fini list through _fini. */
void _init(void);
void _fini(void);
void _init(void)
{
}
void _fini(void)
{
}

/* Any fault or unexpected interrupt: leave with status 3 (the host reports it). */
void pil_fault_handler(void)
{
    _Exit(3);
}

typedef void (*pil_vector)(void);

/* Cortex-M vector table: initial stack pointer, reset, then NMI .. SysTick (15 system entries). */
__attribute__((section(".vectors"), used)) static const pil_vector pil_vectors[16] = {
    (pil_vector)(uintptr_t)__stack_top__,
    pil_reset_handler,
    pil_fault_handler, /* NMI */
    pil_fault_handler, /* HardFault */
    pil_fault_handler, /* MemManage */
    pil_fault_handler, /* BusFault */
    pil_fault_handler, /* UsageFault */
    0, 0, 0, 0,
    pil_fault_handler, /* SVCall */
    pil_fault_handler, /* DebugMonitor */
    0,
    pil_fault_handler, /* PendSV */
    pil_fault_handler, /* SysTick */
};
