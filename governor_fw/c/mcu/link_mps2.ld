/* QEMU mps2-an386 (Cortex-M4F): ZBT SSRAM1 as code memory, SSRAM2/3 as data. */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}
INCLUDE sections.ld
