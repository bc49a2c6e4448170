//! botlab's firmware image for the MBot's RP2040 control board (docs/firmware.md).
//!
//! The main loop polls USB whenever it wakes (sleep.rs: it sleeps until the next pass
//! or USB activity) and runs one pass every 1/220 s of the
//! board's microsecond timer (the period is the generated config's dt_s): read the
//! encoders and the ADC, hand them with the time to the core's board logic
//! (botlab/mbot_board.h, through the shim), write the duties it returns to the
//! H-bridges and queue its frames for CDC1.  Everything the robot decides is in the
//! C core; this file only moves bytes and reads the hardware.
//!
//! Safety: the motors are at 0 from reset; the hardware watchdog is fed once a pass,
//! so a loop that hangs resets the board, which boots stopped; a panic stops the
//! motors and waits for that reset.  An image whose own config the core refuses at
//! init (a corrupted flash: the build validates it) never runs a pass: it keeps the
//! motors off and says why on the console, and is not reset, since a reset would
//! refuse the same config again.
#![no_std]
#![no_main]

mod battery;
mod core_ffi;
mod encoders;
mod fram;
mod motors;
mod hang;
mod pins;
mod sleep;
mod txqueue;
mod usb;

use fugit::ExtU32;
use hal::pac;
use rp2040_hal as hal;
use usb_device::class_prelude::UsbBusAllocator;

/// Boot stage 2 for the board's W25Q080-class QSPI flash: the bootrom copies these
/// 256 bytes to SRAM, checks their CRC and runs them to set up execute-in-place.
#[link_section = ".boot2"]
#[used]
pub static BOOT2: [u8; 256] = rp2040_boot2::BOOT_LOADER_W25Q080;

/// The MBot board's crystal.
const XOSC_HZ: u32 = 12_000_000;
/// A pass that has not fed the watchdog for this long resets the board: about 20
/// passes, so a slow pass never trips it and a hung loop stops the robot at once.
const WATCHDOG_PERIOD_US: u32 = 100_000;
/// The loop stops its USB work this long before each pass: longer than the most
/// it does on one wake (a frame read and the pass's frames queued: about 10 us).
const PASS_LEAD_US: u64 = 25;
/// The console's status line, once a second.
const CONSOLE_EVERY_US: u64 = 1_000_000;
/// A board whose config was refused still wakes this often to feed the watchdog
/// (its period is 100 ms) and to answer USB.
const REFUSED_WAKE_US: u64 = 10_000;
const VERSION: [u8; 3] = parse_version(env!("CARGO_PKG_VERSION"));

const fn parse_version(text: &str) -> [u8; 3] {
    let b = text.as_bytes();
    let mut out = [0u8; 3];
    let (mut i, mut part) = (0, 0);
    while i < b.len() && part < 3 {
        if b[i] == b'.' {
            part += 1;
        } else {
            out[part] = out[part] * 10 + (b[i] - b'0');
        }
        i += 1;
    }
    out
}

fn commit_bytes() -> [u8; 8] {
    let mut out = [0u8; 8];
    for (o, b) in out.iter_mut().zip(env!("BOTLAB_FW_COMMIT").bytes()) {
        *o = b;
    }
    out
}

#[hal::entry]
fn main() -> ! {
    let mut p = pac::Peripherals::take().unwrap();
    // Read before the HAL touches the watchdog: was this boot a watchdog reset?
    let watchdog_reset = p.WATCHDOG.reason().read().timer().bit_is_set();
    let mut watchdog = hal::Watchdog::new(p.WATCHDOG);
    // 125 MHz from PLL_SYS (1500 / 6 / 2), 48 MHz USB from PLL_USB (1200 / 5 / 5):
    // the HAL's defaults for a 12 MHz crystal, as the pico-sdk's.
    let clocks = hal::clocks::init_clocks_and_plls(
        XOSC_HZ, p.XOSC, p.CLOCKS, p.PLL_SYS, p.PLL_USB, &mut p.RESETS, &mut watchdog,
    )
    .ok()
    .unwrap();
    watchdog.start(WATCHDOG_PERIOD_US.micros());
    let mut timer = hal::Timer::new(p.TIMER, &mut p.RESETS, &clocks);
    let mut alarm = timer.alarm_0().unwrap();
    let sio = hal::Sio::new(p.SIO);
    let gpio = hal::gpio::Pins::new(p.IO_BANK0, p.PADS_BANK0, sio.gpio_bank0, &mut p.RESETS);
    let mut io = pins::BoardIo::new(gpio, p.PWM, p.PIO0, p.ADC, p.I2C0, &mut p.RESETS, &clocks);

    let mut fram = [0u8; pins::FRAM_READ_BYTES];
    let fram_len = match io.fram_read(0, &mut fram) {
        Ok(()) => fram.len(),
        Err(()) => 0, // no FRAM: the image's own calibration
    };
    let init_status = core_ffi::init(&fram[..fram_len], VERSION, commit_bytes(), watchdog_reset);

    let bus = UsbBusAllocator::new(hal::usb::UsbBus::new(
        p.USBCTRL_REGS, p.USBCTRL_DPRAM, clocks.usb_clock, true, &mut p.RESETS,
    ));
    let mut ports = usb::ports(&bus, "botlab");
    let mut frames_out: txqueue::TxQueue<4096> = txqueue::TxQueue::new();
    let mut console_out: txqueue::TxQueue<512> = txqueue::TxQueue::new();
    let mut pass_tx = [0u8; core_ffi::PASS_TX_BYTES];
    let mut rx = [0u8; 64];
    let mut line = [0u8; 192];

    if init_status != 0 {
        io.set_duties(0.0, 0.0);
        // The first line a second after boot, as in the loop below: USB is enumerated by then.
        let mut next_console_us = timer.get_counter().ticks() + CONSOLE_EVERY_US;
        loop {
            let now_us = timer.get_counter().ticks();
            if ports.device.poll(&mut [&mut ports.console, &mut ports.frames]) {
                read_all(&mut ports.frames, &mut rx, |_| {});
                read_all(&mut ports.console, &mut rx, |_| {});
            }
            if now_us >= next_console_us {
                next_console_us = now_us + CONSOLE_EVERY_US;
                let n = core_ffi::refused_line(&mut line);
                console_out.push_all(&line[..n]);
            }
            flush(&mut ports.console, &mut console_out);
            watchdog.feed();
            sleep::until(&mut alarm, (now_us + REFUSED_WAKE_US).min(next_console_us));
        }
    }

    let period_ns = u64::from(core_ffi::period_ns());
    let start_us = timer.get_counter().ticks();
    let mut pass_index: u64 = 0;
    let mut next_console_us = start_us + CONSOLE_EVERY_US;
    loop {
        // Passes sit on the grid start + k T (T from the config), never drifting. The
        // loop sleeps between its USB work until PASS_LEAD_US before a pass, then waits
        // for it with nothing else to do, so that a burst of USB work never delays it.
        let due_us = start_us + (pass_index + 1) * period_ns / 1000;
        let wake_us = due_us - PASS_LEAD_US;
        if timer.get_counter().ticks() < wake_us {
            let now_us = timer.get_counter().ticks();
            if ports.device.poll(&mut [&mut ports.console, &mut ports.frames]) {
                read_all(&mut ports.frames, &mut rx, |bytes| core_ffi::receive(bytes, now_us));
                // The console takes no input; drain it so the host's writes never block.
                read_all(&mut ports.console, &mut rx, |_| {});
            }
            flush(&mut ports.frames, &mut frames_out);
            flush(&mut ports.console, &mut console_out);
            // Frames still queued go when the host has taken the last: that wakes it too.
            sleep::until(&mut alarm, wake_us);
            continue;
        }
        while timer.get_counter().ticks() < due_us {}
        // The pass's own time, from here: the USB work above is the loop's, not the pass's.
        let now_us = timer.get_counter().ticks();
        let pass_start_us = now_us;
        let counts = io.encoder_counts();
        let codes = io.adc_codes();
        let (duties, tx_len, _status) = core_ffi::pass(now_us, [counts[0], counts[1]], &codes, &mut pass_tx);
        io.set_duties(duties[0], duties[1]);
        if tx_len > 0 {
            frames_out.push_all(&pass_tx[..tx_len]);
        }
        if let Some((address, bytes)) = core_ffi::persist_request() {
            core_ffi::persisted(io.fram_write(address, bytes).is_ok());
        }
        hang::check();
        watchdog.feed();
        let end_us = timer.get_counter().ticks();
        pass_index += 1;
        // Overran: the pass ended after the next one was due; the missed slots are skipped.
        let next_due_us = start_us + (pass_index + 1) * period_ns / 1000;
        let overran = end_us > next_due_us;
        if overran {
            pass_index = (end_us - start_us) * 1000 / period_ns;
        }
        core_ffi::note_pass((end_us - pass_start_us) as u32, overran);
        // The console's line is the loop's housekeeping, after the pass.
        if end_us >= next_console_us {
            next_console_us += CONSOLE_EVERY_US;
            let n = core_ffi::console_line(end_us, &mut line);
            console_out.push_all(&line[..n]);
        }
    }
}

/// Everything the host has written to `port`, a buffer at a time, to `take`.
fn read_all<B: usb_device::bus::UsbBus>(port: &mut usb::Port<'_, B>, rx: &mut [u8; 64], mut take: impl FnMut(&[u8])) {
    while let Ok(n) = port.read(rx) {
        if n == 0 {
            break;
        }
        take(&rx[..n]);
    }
}

fn flush<B: usb_device::bus::UsbBus, const N: usize>(port: &mut usb::Port<'_, B>, queue: &mut txqueue::TxQueue<N>) {
    loop {
        let head = queue.head();
        if head.is_empty() {
            return;
        }
        match port.write(head) {
            Ok(n) if n > 0 => queue.consume(n),
            _ => return,
        }
    }
}

/// A panic stops the motors (straight to the PWM compare registers: nothing else
/// may be trusted here) and waits for the hardware watchdog, which resets the board.
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    pins::stop_motors_from_anywhere();
    loop {
        cortex_m::asm::nop();
    }
}
