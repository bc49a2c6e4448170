//! The board's FRAM, an MB85RC04V (512 bytes), on I2C0: SDA GPIO 4, SCL GPIO 5, 400 kHz
//! (docs/firmware.md).
//!
//! Addressing: the 9th memory-address bit is bit 0 of the device address, so bytes
//! 0x000..0x0FF answer at 0x50 and 0x100..0x1FF at 0x51; within a device a write is one
//! word-address byte then data, and both reads and writes auto-increment. Transfers are
//! therefore split at the 256-byte boundary.
//!
//! Every transfer is bounded in time. rp2040-hal 0.12's blocking I2C spins without a
//! bound waiting for STOP, for received bytes and for an abort to complete, so a device
//! holding SCL low would hang the main loop; this driver runs the controller (the
//! DW_apb_i2c of the RP2040 datasheet, section 4.3) itself and gives every wait a poll
//! budget. A NACK ends the transfer with `FramError::Nack`; a wait that runs out ends it
//! with `FramError::Timeout` after freeing the bus and resetting and re-initialising the
//! controller, so the next call starts clean.
//!
//! Freeing the bus: up to nine SCL pulses while a device holds SDA low, then a STOP
//! (a device left mid-byte by a reset of the RP2040, or one that hung). `new` does it
//! before the controller is first set up, and every timeout does it again.

use rp2040_hal as hal;

use hal::gpio::bank0::{Gpio4, Gpio5};
use hal::gpio::{
    FunctionI2C, FunctionNull, OutputEnableOverride, OutputOverride, Pin, PullDown, PullUp,
};
use hal::pac;

/// Bytes in the MB85RC04V.
pub const FRAM_SIZE: usize = 512;
/// Device address for bytes 0x000..0x0FF; 0x51 for 0x100..0x1FF.
pub const DEVICE_ADDRESS: u8 = 0x50;
/// SCL rate.
pub const I2C_HZ: u32 = 400_000;

/// Why a transfer failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FramError {
    /// addr + length runs past the 512 bytes (nothing was transferred).
    OutOfRange,
    /// The device did not acknowledge its address or a byte (absent or busy).
    Nack,
    /// The controller aborted for another reason (arbitration lost...): TX_ABRT_SOURCE.
    Abort(u32),
    /// A step did not complete within its budget (bus held or controller stuck); the
    /// controller was reset.
    Timeout,
}

/// A pin as `hal::gpio::Pins::new` hands it out (after reset: no function, pull-down).
pub type ResetPin<I> = Pin<I, FunctionNull, PullDown>;

// IC_CON bits (datasheet 4.3.17).
const CON_MASTER_MODE: u32 = 1 << 0;
const CON_SPEED_FAST: u32 = 2 << 1;
const CON_RESTART_EN: u32 = 1 << 5;
const CON_SLAVE_DISABLE: u32 = 1 << 6;
const CON_TX_EMPTY_CTRL: u32 = 1 << 8;
// IC_DATA_CMD bits.
const CMD_READ: u32 = 1 << 8;
const CMD_STOP: u32 = 1 << 9;
const CMD_RESTART: u32 = 1 << 10;
// IC_STATUS bits.
const STATUS_TFNF: u32 = 1 << 1;
// IC_RAW_INTR_STAT bits.
const INTR_TX_ABRT: u32 = 1 << 6;
const INTR_STOP_DET: u32 = 1 << 9;
// IC_TX_ABRT_SOURCE: the NACK causes (7-bit address, data byte).
const ABRT_NACK_MASK: u32 = (1 << 0) | (1 << 3);
// IC_ENABLE bits.
const ENABLE_ENABLE: u32 = 1 << 0;
/// RESETS bit of I2C0.
const RESET_BIT_I2C0: u32 = 1 << 3;
/// RESETS atomic set / clear aliases (datasheet 2.1.2), so resetting I2C0 touches no
/// other block's bit (and needs no `&mut RESETS` after `new`).
const RESETS_SET: *mut u32 = (0x4000_C000u32 + 0x2000) as *mut u32;
const RESETS_CLR: *mut u32 = (0x4000_C000u32 + 0x3000) as *mut u32;

/// Polls allowed for one step (FIFO space, a received byte, the STOP). One byte on the
/// bus is 9 bits at 400 kHz = 22.5 us; a poll of an APB register costs at least ~4
/// system cycles (32 ns), so 6 000 polls is at least 190 us, over 8 byte times: only a
/// dead or held bus runs it out. At most ~1 ms per step in practice.
const STEP_POLLS: u32 = 6_000;

/// The FRAM on I2C0.
pub struct Fram {
    i2c: pac::I2C0,
    sys_clock_hz: u32,
    sda: SdaPin,
    scl: SclPin,
}

impl Fram {
    /// Takes I2C0 and GPIO 4 (SDA) and 5 (SCL) (from `hal::gpio::Pins::new`), frees the
    /// bus, resets the controller and sets it up for 400 kHz.
    /// `sys_clock_hz` is clk_sys (125 MHz on the MBot: `clocks.system_clock.freq()`).
    pub fn new(
        i2c0: pac::I2C0,
        sda: ResetPin<Gpio4>,
        scl: ResetPin<Gpio5>,
        sys_clock_hz: u32,
    ) -> Self {
        let mut fram = Fram {
            i2c: i2c0,
            sys_clock_hz,
            sda: sda.reconfigure(),
            scl: scl.reconfigure(),
        };
        fram.restart();
        fram
    }

    /// Reads `buf.len()` bytes from `addr` on. An empty `buf` reads nothing and succeeds.
    pub fn read(&mut self, addr: usize, buf: &mut [u8]) -> Result<(), FramError> {
        check_range(addr, buf.len())?;
        let mut at = addr;
        let mut rest = buf;
        while !rest.is_empty() {
            let n = rest.len().min(256 - (at & 0xFF));
            let (head, tail) = rest.split_at_mut(n);
            self.read_within(at, head)?;
            at += n;
            rest = tail;
        }
        Ok(())
    }

    /// Writes `data` from `addr` on. An empty `data` writes nothing and succeeds.
    pub fn write(&mut self, addr: usize, data: &[u8]) -> Result<(), FramError> {
        check_range(addr, data.len())?;
        let mut at = addr;
        let mut rest = data;
        while !rest.is_empty() {
            let n = rest.len().min(256 - (at & 0xFF));
            self.write_within(at, &rest[..n])?;
            at += n;
            rest = &rest[n..];
        }
        Ok(())
    }

    /// One transfer inside one 256-byte half: START, device, word address, data, STOP.
    fn write_within(&mut self, addr: usize, data: &[u8]) -> Result<(), FramError> {
        self.begin(addr)?;
        let last = data.len() - 1;
        self.push(addr as u32 & 0xFF)?;
        for (i, &byte) in data.iter().enumerate() {
            let stop = if i == last { CMD_STOP } else { 0 };
            self.push(byte as u32 | stop)?;
        }
        self.finish()
    }

    /// START, device, word address, RESTART, device + read, bytes, STOP.
    fn read_within(&mut self, addr: usize, buf: &mut [u8]) -> Result<(), FramError> {
        self.begin(addr)?;
        self.push(addr as u32 & 0xFF)?;
        let last = buf.len() - 1;
        for (i, byte) in buf.iter_mut().enumerate() {
            let mut cmd = CMD_READ;
            if i == 0 {
                cmd |= CMD_RESTART;
            }
            if i == last {
                cmd |= CMD_STOP;
            }
            // One read command in flight at a time: the RX FIFO can never overflow, and
            // while the TX FIFO is empty the controller holds the bus (SCL low) waiting.
            self.push(cmd)?;
            *byte = self.pop()?;
        }
        self.finish()
    }

    /// Targets the device holding `addr` (TAR can change only while disabled).
    fn begin(&mut self, addr: usize) -> Result<(), FramError> {
        let device = DEVICE_ADDRESS as u32 | ((addr as u32 >> 8) & 1);
        self.i2c.ic_enable().write(|w| unsafe { w.bits(0) });
        if !self.poll(|i2c| i2c.ic_enable_status().read().bits() & 1 == 0) {
            return Err(self.recover());
        }
        self.i2c.ic_tar().write(|w| unsafe { w.bits(device) });
        // Stale flags from an earlier transfer must not end this one.
        let _ = self.i2c.ic_clr_intr().read();
        self.i2c
            .ic_enable()
            .write(|w| unsafe { w.bits(ENABLE_ENABLE) });
        Ok(())
    }

    /// Queues one DATA_CMD word, when the TX FIFO has room; fails on an abort.
    fn push(&mut self, word: u32) -> Result<(), FramError> {
        let mut ok = false;
        for _ in 0..STEP_POLLS {
            self.check_abort()?;
            if self.i2c.ic_status().read().bits() & STATUS_TFNF != 0 {
                ok = true;
                break;
            }
        }
        if !ok {
            return Err(self.recover());
        }
        self.i2c.ic_data_cmd().write(|w| unsafe { w.bits(word) });
        Ok(())
    }

    /// Takes one received byte.
    fn pop(&mut self) -> Result<u8, FramError> {
        for _ in 0..STEP_POLLS {
            self.check_abort()?;
            if self.i2c.ic_rxflr().read().bits() != 0 {
                return Ok(self.i2c.ic_data_cmd().read().bits() as u8);
            }
        }
        Err(self.recover())
    }

    /// Waits for the STOP that ends the transfer.
    fn finish(&mut self) -> Result<(), FramError> {
        for _ in 0..STEP_POLLS {
            self.check_abort()?;
            if self.i2c.ic_raw_intr_stat().read().bits() & INTR_STOP_DET != 0 {
                let _ = self.i2c.ic_clr_stop_det().read();
                // A NACK of the last byte raises TX_ABRT together with STOP_DET.
                return self.check_abort();
            }
        }
        Err(self.recover())
    }

    /// An abort (the hardware then sends STOP and flushes its FIFOs) as an error.
    fn check_abort(&mut self) -> Result<(), FramError> {
        if self.i2c.ic_raw_intr_stat().read().bits() & INTR_TX_ABRT == 0 {
            return Ok(());
        }
        let source = self.i2c.ic_tx_abrt_source().read().bits();
        let _ = self.i2c.ic_clr_tx_abrt().read();
        // Let the STOP the hardware sends after an abort finish (bounded), so the next
        // transfer does not start on a busy bus.
        let _ = self.poll(|i2c| i2c.ic_raw_intr_stat().read().bits() & INTR_STOP_DET != 0);
        let _ = self.i2c.ic_clr_stop_det().read();
        if source & ABRT_NACK_MASK != 0 {
            Err(FramError::Nack)
        } else {
            Err(FramError::Abort(source))
        }
    }

    /// A step ran out: the controller may be mid-transfer and a device may hold the bus.
    fn recover(&mut self) -> FramError {
        self.restart();
        FramError::Timeout
    }

    /// Bus freed, controller reset and set up again.
    fn restart(&mut self) {
        free_bus(&mut self.sda, &mut self.scl, self.sys_clock_hz);
        reset_i2c0();
        self.configure();
    }

    /// Controller set-up: master, fast mode, 7-bit addresses, 400 kHz timing.
    fn configure(&self) {
        let i2c = &self.i2c;
        i2c.ic_enable().write(|w| unsafe { w.bits(0) });
        i2c.ic_con().write(|w| unsafe {
            w.bits(
                CON_MASTER_MODE
                    | CON_SPEED_FAST
                    | CON_RESTART_EN
                    | CON_SLAVE_DISABLE
                    | CON_TX_EMPTY_CTRL,
            )
        });
        i2c.ic_tx_tl().write(|w| unsafe { w.bits(0) });
        i2c.ic_rx_tl().write(|w| unsafe { w.bits(0) });
        let t = scl_timing(self.sys_clock_hz, I2C_HZ);
        i2c.ic_fs_scl_hcnt()
            .write(|w| unsafe { w.bits(t.high_counts) });
        i2c.ic_fs_scl_lcnt()
            .write(|w| unsafe { w.bits(t.low_counts) });
        i2c.ic_fs_spklen()
            .write(|w| unsafe { w.bits(t.spike_counts) });
        i2c.ic_sda_hold()
            .modify(|r, w| unsafe { w.bits((r.bits() & !0xFFFF) | t.sda_hold_counts) });
        i2c.ic_enable().write(|w| unsafe { w.bits(ENABLE_ENABLE) });
    }

    fn poll(&self, mut done: impl FnMut(&pac::i2c0::RegisterBlock) -> bool) -> bool {
        for _ in 0..STEP_POLLS {
            if done(&self.i2c) {
                return true;
            }
        }
        false
    }
}

/// SCL timing in system-clock counts.
#[derive(Debug, PartialEq, Eq)]
pub struct SclTiming {
    pub high_counts: u32,
    pub low_counts: u32,
    pub spike_counts: u32,
    pub sda_hold_counts: u32,
}

/// The counts for `scl_hz` from `sys_hz`: the period rounded to whole counts, 60 % of it
/// low and 40 % high (fast mode needs tLOW >= 1.3 us, tHIGH >= 0.6 us: at 400 kHz the
/// 2.5 us period gives 1.5 us and 1.0 us); a spike filter of tLOW / 16 (at least 1); an
/// SDA hold of 300 ns (the I2C specification's minimum data hold, plus one count).
/// At 125 MHz and 400 kHz: period 313, low 187, high 126, spike 11, hold 38.
pub fn scl_timing(sys_hz: u32, scl_hz: u32) -> SclTiming {
    let period = (sys_hz + scl_hz / 2) / scl_hz;
    let low = period * 3 / 5;
    let high = period - low;
    SclTiming {
        high_counts: high,
        low_counts: low,
        spike_counts: if low < 16 { 1 } else { low / 16 },
        sda_hold_counts: sys_hz * 3 / 10_000_000 + 1,
    }
}

fn check_range(addr: usize, len: usize) -> Result<(), FramError> {
    match addr.checked_add(len) {
        Some(end) if end <= FRAM_SIZE => Ok(()),
        _ => Err(FramError::OutOfRange),
    }
}

type SdaPin = Pin<Gpio4, FunctionI2C, PullUp>;
type SclPin = Pin<Gpio5, FunctionI2C, PullUp>;

/// Frees a bus a device holds (SDA low, mid-byte after an RP2040 reset or a hang): up
/// to nine SCL pulses at ~100 kHz until SDA is released, then a STOP. Done with the
/// pads' overrides, so it works whatever the I2C block is doing: output forced low,
/// output enable toggled (open drain: the pull-ups and the board's resistors make the
/// highs). At the end both overrides go back to the I2C function.
fn free_bus(sda: &mut SdaPin, scl: &mut SclPin, sys_clock_hz: u32) {
    use embedded_hal::digital::InputPin;
    let half_period_cycles = sys_clock_hz / 200_000; // 5 us
    let float = OutputEnableOverride::Disable;
    let low = OutputEnableOverride::Enable;
    sda.set_output_enable_override(float);
    scl.set_output_enable_override(float);
    sda.set_output_override(OutputOverride::AlwaysLow);
    scl.set_output_override(OutputOverride::AlwaysLow);
    cortex_m::asm::delay(half_period_cycles);
    for _ in 0..9 {
        // The pad's input reads the line whatever drives it.
        if sda.as_input().is_high().unwrap_or(true) {
            break;
        }
        scl.set_output_enable_override(low);
        cortex_m::asm::delay(half_period_cycles);
        scl.set_output_enable_override(float);
        cortex_m::asm::delay(half_period_cycles);
    }
    // STOP: SDA falls while SCL is low, then SCL rises, then SDA rises.
    scl.set_output_enable_override(low);
    cortex_m::asm::delay(half_period_cycles);
    sda.set_output_enable_override(low);
    cortex_m::asm::delay(half_period_cycles);
    scl.set_output_enable_override(float);
    cortex_m::asm::delay(half_period_cycles);
    sda.set_output_enable_override(float);
    cortex_m::asm::delay(half_period_cycles);
    sda.set_output_override(OutputOverride::DontInvert);
    scl.set_output_override(OutputOverride::DontInvert);
    sda.set_output_enable_override(OutputEnableOverride::Normal);
    scl.set_output_enable_override(OutputEnableOverride::Normal);
}

/// Resets I2C0 through the RESETS atomic aliases (only its bit is written) and waits
/// (bounded) for the reset to be done.
fn reset_i2c0() {
    // SAFETY: write-only atomic set / clear aliases of RESETS; only the I2C0 bit changes.
    unsafe {
        core::ptr::write_volatile(RESETS_SET, RESET_BIT_I2C0);
        core::ptr::write_volatile(RESETS_CLR, RESET_BIT_I2C0);
    }
    // SAFETY: a read of RESET_DONE, which has no side effect.
    let resets = unsafe { &*pac::RESETS::ptr() };
    for _ in 0..STEP_POLLS {
        if resets.reset_done().read().bits() & RESET_BIT_I2C0 != 0 {
            break;
        }
    }
}
