//! The board's I/O on the MBot Classic's pins, one facade over the drivers
//! (motors.rs, encoders.rs, battery.rs, fram.rs) so that main.rs reads as the loop.

use hal::pac;
use hal::Clock;
use rp2040_hal as hal;

use crate::{battery, encoders, fram, motors};

/// The FRAM bytes read at boot: the stock block at 0 and botlab's at 0x80.
pub const FRAM_READ_BYTES: usize = 256;

pub struct BoardIo {
    motors: motors::Motors,
    encoders: encoders::Encoders,
    analog: battery::Analog,
    fram: fram::Fram,
}

impl BoardIo {
    pub fn new(
        gpio: hal::gpio::Pins,
        pwm: pac::PWM,
        pio0: pac::PIO0,
        adc: pac::ADC,
        i2c0: pac::I2C0,
        resets: &mut pac::RESETS,
        clocks: &hal::clocks::ClocksManager,
    ) -> Self {
        let slices = hal::pwm::Slices::new(pwm, resets);
        // The motors first: every output at 0 before anything else can take time.
        let motors = motors::Motors::new(slices.pwm1, slices.pwm6, gpio.gpio2, gpio.gpio3, gpio.gpio12,
                                         gpio.gpio13, gpio.gpio14, gpio.gpio15);
        let encoders = encoders::Encoders::new(pio0, resets, gpio.gpio6, gpio.gpio7, gpio.gpio8, gpio.gpio9,
                                               gpio.gpio10, gpio.gpio11);
        let analog = battery::Analog::new(adc, resets, gpio.gpio26, gpio.gpio27, gpio.gpio28, gpio.gpio29);
        let fram = fram::Fram::new(i2c0, gpio.gpio4, gpio.gpio5, clocks.system_clock.freq().to_Hz());
        Self { motors, encoders, analog, fram }
    }

    pub fn encoder_counts(&mut self) -> [u32; 3] {
        self.encoders.counts()
    }

    pub fn adc_codes(&mut self) -> [u16; 4] {
        self.analog.read_codes()
    }

    pub fn set_duties(&mut self, left: f32, right: f32) {
        self.motors.set_duty(0, left);
        self.motors.set_duty(1, right);
    }

    pub fn fram_read(&mut self, address: u16, out: &mut [u8]) -> Result<(), ()> {
        self.fram.read(usize::from(address), out).map_err(|_| ())
    }

    pub fn fram_write(&mut self, address: u16, bytes: &[u8]) -> Result<(), ()> {
        self.fram.write(usize::from(address), bytes).map_err(|_| ())
    }
}

/// Zero duty on every motor channel (PWM slices 1 and 6: GPIO 2, 3, 12), written
/// straight to the compare registers; for the panic handler.
pub fn stop_motors_from_anywhere() {
    let pwm = unsafe { &*pac::PWM::ptr() };
    pwm.ch(1).cc().write(|w| unsafe { w.bits(0) });
    pwm.ch(6).cc().write(|w| unsafe { w.bits(0) });
}
