//! Sign/magnitude drive of the MBot Classic's three motor channels (docs/firmware.md).
//!
//! Each channel is a PWM pin (magnitude) and a DIR pin (sign) into the board's H-bridge
//! driver. PWM runs at 10 kHz: the 125 MHz system clock, divider 1, TOP 12 499, so one
//! period is 12 500 counts (125e6 / 12 500 = 10 kHz) and a compare of 12 500 is fully on.
//!
//! | motor       | PWM pin (slice/channel) | DIR pin |
//! |-------------|-------------------------|---------|
//! | 0 (left)    | GPIO 2 (slice 1 A)      | GPIO 14 |
//! | 1 (right)   | GPIO 3 (slice 1 B)      | GPIO 15 |
//! | 2 (spare)   | GPIO 12 (slice 6 A)     | GPIO 13 |
//!
//! Direction convention: DIR high drives forward (positive duty), DIR low backward. This
//! is the stock MBot firmware's convention (mbot-project/mbot_firmware,
//! mbot/src/motor/motor.c, `mbot_motor_set_duty` puts the DIR pin to `duty >= 0`), so
//! wheel polarity calibrations made with the stock firmware carry over. At duty 0 this
//! driver puts DIR low (stock: high): with the PWM pin held low the level does not
//! matter to the bridge, and "stopped" is then the same all-outputs-low state as a
//! board just out of reset.

use embedded_hal::digital::OutputPin;
use embedded_hal::pwm::SetDutyCycle;
use rp2040_hal as hal;

use hal::gpio::bank0::{Gpio12, Gpio13, Gpio14, Gpio15, Gpio2, Gpio3};
use hal::gpio::{FunctionNull, FunctionPwm, FunctionSioOutput, Pin, PinState, PullDown};
use hal::pwm::{FreeRunning, Pwm1, Pwm6, Slice};

/// PWM counter wrap value: the counter runs 0..=TOP, so a period is TOP + 1 counts.
pub const PWM_TOP: u16 = 12_499;
/// Compare value that keeps the output high for the whole period (duty 1.0).
pub const PWM_FULL: u16 = PWM_TOP + 1;
/// Number of motor channels on the board.
pub const MOTOR_COUNT: usize = 3;

/// A pin as `hal::gpio::Pins::new` hands it out (after reset: no function, pull-down).
pub type ResetPin<I> = Pin<I, FunctionNull, PullDown>;
type Dir<I> = Pin<I, FunctionSioOutput, PullDown>;
type PwmOut<I> = Pin<I, FunctionPwm, PullDown>;

/// The three motor outputs. Owns PWM slices 1 and 6 and GPIO 2, 3, 12, 13, 14, 15.
pub struct Motors {
    slice1: Slice<Pwm1, FreeRunning>,
    slice6: Slice<Pwm6, FreeRunning>,
    dir0: Dir<Gpio14>,
    dir1: Dir<Gpio15>,
    dir2: Dir<Gpio13>,
    /// Held so no one else can reconfigure the PWM pins; the slices drive them.
    _pwm_pins: (PwmOut<Gpio2>, PwmOut<Gpio3>, PwmOut<Gpio12>),
    /// Last compare and direction written per motor, for `outputs()`.
    state: [(u16, bool); MOTOR_COUNT],
}

/// Compare value and DIR level for a duty in [-1, 1].
///
/// Out-of-range duties are clamped; NaN is treated as 0 (a corrupt command must stop the
/// wheel, not drive it at full speed). compare = round(|duty| * (TOP + 1)), so 1.0 gives
/// TOP + 1 (always on) and 0.5 gives 6 250 counts of 12 500.
pub fn duty_to_compare(duty: f32) -> (u16, bool) {
    let d = if duty.is_nan() {
        0.0
    } else if duty > 1.0 {
        1.0
    } else if duty < -1.0 {
        -1.0
    } else {
        duty
    };
    let magnitude = if d < 0.0 { -d } else { d };
    // magnitude is in [0, 1]: +0.5 then truncation rounds half up; the `min` guards
    // against float rounding ever giving more than a full period.
    let compare = ((magnitude * PWM_FULL as f32 + 0.5) as u32).min(PWM_FULL as u32) as u16;
    (compare, d > 0.0)
}

impl Motors {
    /// Configures the slices (10 kHz, all compares 0) and pins, and leaves every output
    /// low: PWM compares 0 and DIR pins low, the state of a board just out of reset.
    ///
    /// The slices come from `hal::pwm::Slices::new(pac.PWM, &mut pac.RESETS)` (fields
    /// `pwm1`, `pwm6`); the pins from `hal::gpio::Pins::new` (`gpio2` ... `gpio15`).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        mut slice1: Slice<Pwm1, FreeRunning>,
        mut slice6: Slice<Pwm6, FreeRunning>,
        pwm0: ResetPin<Gpio2>,
        pwm1: ResetPin<Gpio3>,
        pwm2: ResetPin<Gpio12>,
        dir2: ResetPin<Gpio13>,
        dir0: ResetPin<Gpio14>,
        dir1: ResetPin<Gpio15>,
    ) -> Self {
        // DIR low before anything drives the bridge.
        let dir0 = dir0.into_push_pull_output_in_state(PinState::Low);
        let dir1 = dir1.into_push_pull_output_in_state(PinState::Low);
        let dir2 = dir2.into_push_pull_output_in_state(PinState::Low);
        configure_10khz(&mut slice1, &mut slice6);
        let pwm_pins = (
            slice1.channel_a.output_to(pwm0),
            slice1.channel_b.output_to(pwm1),
            slice6.channel_a.output_to(pwm2),
        );
        slice1.enable();
        slice6.enable();
        Motors {
            slice1,
            slice6,
            dir0,
            dir1,
            dir2,
            _pwm_pins: pwm_pins,
            state: [(0, false); MOTOR_COUNT],
        }
    }

    /// Sets motor `index` (0 left, 1 right, 2 spare) to `duty` in [-1, 1] (see
    /// `duty_to_compare`). An index of 3 or more is ignored: there is no such output.
    /// The new compare takes effect at the next PWM period (the hardware double-buffers
    /// it), so a change never produces a runt pulse.
    pub fn set_duty(&mut self, index: usize, duty: f32) {
        if index >= MOTOR_COUNT {
            return;
        }
        let (compare, forward) = duty_to_compare(duty);
        let level = if forward {
            PinState::High
        } else {
            PinState::Low
        };
        // Infallible: RP2040 GPIO and PWM writes cannot fail.
        let _ = match index {
            0 => {
                let _ = self.dir0.set_state(level);
                self.slice1.channel_a.set_duty_cycle(compare)
            }
            1 => {
                let _ = self.dir1.set_state(level);
                self.slice1.channel_b.set_duty_cycle(compare)
            }
            _ => {
                let _ = self.dir2.set_state(level);
                self.slice6.channel_a.set_duty_cycle(compare)
            }
        };
        self.state[index] = (compare, forward);
    }

    /// All three motors to duty 0 (PWM low, DIR low).
    #[allow(dead_code)] // API for the main loop's stop paths
    pub fn stop(&mut self) {
        for index in 0..MOTOR_COUNT {
            self.set_duty(index, 0.0);
        }
    }

    /// The (compare, DIR high) last written per motor; compare is out of `PWM_FULL`.
    #[allow(dead_code)] // API for status reporting and tests
    pub fn outputs(&self) -> [(u16, bool); MOTOR_COUNT] {
        self.state
    }
}

/// Both slices: free-running, no phase correction, divider 1, TOP 12 499, compares 0.
fn configure_10khz(slice1: &mut Slice<Pwm1, FreeRunning>, slice6: &mut Slice<Pwm6, FreeRunning>) {
    // default_config zeroes the compares, the counter and inversion, divider 1.
    slice1.default_config();
    slice6.default_config();
    slice1.set_top(PWM_TOP);
    slice6.set_top(PWM_TOP);
    slice1.set_div_int(1);
    slice6.set_div_int(1);
    slice1.set_div_frac(0);
    slice6.set_div_frac(0);
}
