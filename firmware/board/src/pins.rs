//! The board's I/O on the MBot Classic's pins, one facade over the drivers
//! (motors.rs, encoders.rs, battery.rs, fram.rs) so that main.rs reads as the loop.

use rp2040_hal as hal;
use hal::pac;

/// The FRAM bytes read at boot: the stock block at 0 and botlab's at 0x80.
pub const FRAM_READ_BYTES: usize = 256;

pub struct BoardIo {
    _pwm: pac::PWM,
}

impl BoardIo {
    pub fn new(
        _gpio: hal::gpio::Pins,
        pwm: pac::PWM,
        _pio0: pac::PIO0,
        _adc: pac::ADC,
        _i2c0: pac::I2C0,
        _resets: &mut pac::RESETS,
        _clocks: &hal::clocks::ClocksManager,
    ) -> Self {
        Self { _pwm: pwm }
    }

    pub fn encoder_counts(&mut self) -> [u32; 3] {
        [0; 3]
    }

    pub fn adc_codes(&mut self) -> [u16; 4] {
        [0, 0, 0, 3300]
    }

    pub fn set_duties(&mut self, _left: f32, _right: f32) {}

    pub fn fram_read(&mut self, _address: u16, _out: &mut [u8]) -> Result<(), ()> {
        Err(())
    }

    pub fn fram_write(&mut self, _address: u16, _bytes: &[u8]) -> Result<(), ()> {
        Err(())
    }
}

/// Zero duty on every motor channel (PWM slices 1 and 6: GPIO 2, 3, 12), written
/// straight to the compare registers; for the panic handler.
pub fn stop_motors_from_anywhere() {
    let pwm = unsafe { &*pac::PWM::ptr() };
    pwm.ch(1).cc().write(|w| unsafe { w.bits(0) });
    pwm.ch(6).cc().write(|w| unsafe { w.bits(0) });
}
