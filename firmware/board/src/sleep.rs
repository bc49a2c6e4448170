//! The main loop sleeps (WFI) until its next pass is due or USB needs it, instead of
//! spinning: less power on the robot, and an emulator skips the idle time.
//!
//! Two interrupts wake it, the timer's alarm 0 at the pass's due time and the USB
//! controller (rp2040-hal enables its setup, buffer, reset and suspend events).
//! Their handlers only mask themselves in the NVIC: the loop does the work, and an
//! interrupt left enabled would fire again at once, since both are level-triggered
//! until the loop has cleared them. The check and the WFI run with PRIMASK set, so
//! an interrupt that comes between them is not lost: WFI then returns at once.
//! A status that stays set (a suspended bus) only keeps the loop awake, as before.

use cortex_m::peripheral::NVIC;
use hal::pac::{interrupt, Interrupt};
use hal::timer::{Alarm, Alarm0, Instant};
use rp2040_hal as hal;

/// Sleeps until due_us on the board's timer, or until USB has work; returns at once
/// when due_us has passed.
pub fn until(alarm: &mut Alarm0, due_us: u64) {
    alarm.clear_interrupt();
    if alarm.schedule_at(Instant::from_ticks(due_us)).is_err() {
        return; // already due
    }
    alarm.enable_interrupt();
    cortex_m::interrupt::free(|_| {
        // SAFETY: unmasking two interrupts whose handlers below touch nothing shared.
        unsafe {
            NVIC::unmask(Interrupt::USBCTRL_IRQ);
            NVIC::unmask(Interrupt::TIMER_IRQ_0);
        }
        if !NVIC::is_pending(Interrupt::USBCTRL_IRQ) && !NVIC::is_pending(Interrupt::TIMER_IRQ_0) {
            cortex_m::asm::wfi();
        }
    });
}

#[interrupt]
fn USBCTRL_IRQ() {
    NVIC::mask(Interrupt::USBCTRL_IRQ);
}

#[interrupt]
fn TIMER_IRQ_0() {
    NVIC::mask(Interrupt::TIMER_IRQ_0);
}
