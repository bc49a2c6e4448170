//! One-shot reads of the four ADC inputs, GPIO 26..29 = channels 0..3; channel 3 is
//! the battery (the board divides the motor supply by 5 onto it) (docs/firmware.md).
//!
//! The ADC runs from clk_adc, the 48 MHz USB PLL; a conversion takes 96 of its cycles,
//! 2 us. `read_codes` converts the four channels in turn, about 8 us. Every wait is
//! bounded: a conversion that does not finish, or that the ADC flags as failed, reads as
//! `INVALID_CODE` (outside the 12-bit range, so it cannot pass for a voltage).
//!
//! Drives the ADC registers itself rather than through `hal::adc::Adc`, whose waits for
//! READY have no bound.

use rp2040_hal as hal;

use hal::adc::AdcPin;
use hal::gpio::bank0::{Gpio26, Gpio27, Gpio28, Gpio29};
use hal::gpio::{FunctionNull, FunctionSioInput, Pin, PullDown, PullNone};
use hal::pac;

/// Number of external ADC channels (GPIO 26..29).
pub const CHANNEL_COUNT: usize = 4;
/// The channel wired to the battery divider.
#[allow(dead_code)] // documents the wiring; callers index `read_codes` with it
pub const BATTERY_CHANNEL: usize = 3;
/// What a channel reads when its conversion failed or timed out.
pub const INVALID_CODE: u16 = 0xFFFF;
/// Largest valid code: 12 bits.
pub const MAX_CODE: u16 = 0x0FFF;
/// Polls of CS.READY before giving up. A conversion is 2 us = 250 system cycles and a
/// poll takes at least 4, so 2 000 polls (over 64 us) is far beyond a working ADC.
const READY_POLLS: u32 = 2_000;
/// RESETS bit of the ADC.
const RESET_BIT_ADC: u32 = 1 << 0;

/// A pin as `hal::gpio::Pins::new` hands it out (after reset: no function, pull-down).
pub type ResetPin<I> = Pin<I, FunctionNull, PullDown>;
type AnalogPin<I> = AdcPin<Pin<I, FunctionSioInput, PullNone>>;

/// The ADC and its four input pins.
pub struct Analog {
    adc: pac::ADC,
    _pins: (
        AnalogPin<Gpio26>,
        AnalogPin<Gpio27>,
        AnalogPin<Gpio28>,
        AnalogPin<Gpio29>,
    ),
}

/// An ADC pin: no pulls (a pull resistor would load the battery divider and bias the
/// reading), digital input and output off (`AdcPin::new` does that).
fn analog<I>(pin: ResetPin<I>) -> AnalogPin<I>
where
    I: hal::gpio::PinId + hal::gpio::ValidFunction<FunctionSioInput>,
{
    // Ok for GPIO 26..29, the only pins this module's types admit.
    AdcPin::new(pin.into_floating_input()).ok().unwrap()
}

impl Analog {
    /// Takes the ADC (reset and enabled here) and GPIO 26..29 (from `hal::gpio::Pins::new`:
    /// `gpio26` ... `gpio29`). clk_adc must already run (`init_clocks_and_plls` does it).
    pub fn new(
        adc: pac::ADC,
        resets: &mut pac::RESETS,
        p26: ResetPin<Gpio26>,
        p27: ResetPin<Gpio27>,
        p28: ResetPin<Gpio28>,
        p29: ResetPin<Gpio29>,
    ) -> Self {
        resets
            .reset()
            .modify(|r, w| unsafe { w.bits(r.bits() | RESET_BIT_ADC) });
        resets
            .reset()
            .modify(|r, w| unsafe { w.bits(r.bits() & !RESET_BIT_ADC) });
        for _ in 0..READY_POLLS {
            if resets.reset_done().read().bits() & RESET_BIT_ADC != 0 {
                break;
            }
        }
        adc.cs().write(|w| w.en().set_bit());
        Analog {
            adc,
            _pins: (analog(p26), analog(p27), analog(p28), analog(p29)),
        }
    }

    /// One conversion of each channel 0..3, in that order: 12-bit codes (0..4095), or
    /// `INVALID_CODE` for a channel whose conversion failed or timed out.
    pub fn read_codes(&mut self) -> [u16; CHANNEL_COUNT] {
        let mut codes = [INVALID_CODE; CHANNEL_COUNT];
        for (channel, code) in codes.iter_mut().enumerate() {
            *code = self.read_channel(channel as u8);
        }
        codes
    }

    fn read_channel(&mut self, channel: u8) -> u16 {
        // A conversion still running (none should be) must end before AINSEL changes.
        if !self.wait_ready() {
            return INVALID_CODE;
        }
        self.adc.cs().write(|w| unsafe {
            w.en().set_bit();
            w.ainsel().bits(channel);
            w.start_once().set_bit()
        });
        if !self.wait_ready() {
            return INVALID_CODE;
        }
        if self.adc.cs().read().err().bit_is_set() {
            return INVALID_CODE;
        }
        self.adc.result().read().result().bits() & MAX_CODE
    }

    fn wait_ready(&self) -> bool {
        for _ in 0..READY_POLLS {
            if self.adc.cs().read().ready().bit_is_set() {
                return true;
            }
        }
        false
    }
}
