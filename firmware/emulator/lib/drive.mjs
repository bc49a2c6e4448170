// Reads what the image drives on a motor's pins: the PWM duty on the PWM pin
// (from the slice's enable, compare, TOP and output inversion, with the pin's
// function and output override) and the level of the DIR pin.

const FUNCTION_PWM = 4;
const FUNCTION_SIO = 5;
const CSR_EN = 1 << 0;
const CSR_A_INV = 1 << 2;
const CSR_B_INV = 1 << 3;
const OVERRIDE_LOW = 2;
const OVERRIDE_HIGH = 3;

/** Fraction of time (0..1) the pin is high, as the image drives it now. */
export function pwmDuty(rp2040, pin) {
  const gpio = rp2040.gpio[pin];
  if (gpio.outputOverride === OVERRIDE_LOW) return 0;
  if (gpio.outputOverride === OVERRIDE_HIGH) return 1;
  const fn = gpio.functionSelect;
  if (fn === FUNCTION_SIO) return gpio.outputEnable && gpio.outputValue ? 1 : 0;
  if (fn !== FUNCTION_PWM) return 0; // not driven: the driver input is pulled low
  const channel = rp2040.pwm.channels[(pin >> 1) & 7];
  const isB = (pin & 1) === 1;
  let duty;
  if (!(channel.csr & CSR_EN)) {
    duty = 0; // a stopped slice holds its output; the image stops it low
  } else {
    const compare = isB ? channel.cc >>> 16 : channel.cc & 0xffff;
    duty = Math.min(1, compare / (channel.top + 1));
  }
  if (channel.csr & (isB ? CSR_B_INV : CSR_A_INV)) duty = 1 - duty;
  return duty;
}

/** The level (0/1) the DIR pin is driven to; 0 when it is not an output. */
export function pinLevel(rp2040, pin) {
  const gpio = rp2040.gpio[pin];
  return gpio.outputEnable && gpio.outputValue ? 1 : 0;
}

/** Signed duty: magnitude from PWM, sign from DIR (forward at forwardDirLevel). */
export function signedDuty(rp2040, pwmPin, dirPin, forwardDirLevel = 1) {
  const duty = pwmDuty(rp2040, pwmPin);
  return pinLevel(rp2040, dirPin) === forwardDirLevel ? duty : -duty;
}
