//! A debugger's way to prove the hardware watchdog: writing HANG_MAGIC into
//! `BOTLAB_HANG_REQUEST` (its address is in the ELF's symbol table) makes the main
//! loop spin without feeding the watchdog, as a hung driver would; the board then
//! resets and boots stopped.  Nothing on the link can reach it (docs/firmware.md,
//! "Safety"); the emulator's test uses it.

/// "HANG" in ASCII.
pub const HANG_MAGIC: u32 = 0x4841_4E47;

#[no_mangle]
#[used]
pub static mut BOTLAB_HANG_REQUEST: u32 = 0;

pub fn check() {
    // Volatile: the write comes from outside the program.
    if unsafe { core::ptr::read_volatile(core::ptr::addr_of!(BOTLAB_HANG_REQUEST)) } == HANG_MAGIC {
        loop {
            cortex_m::asm::nop();
        }
    }
}
