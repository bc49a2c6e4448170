// Runs rp2040js's PIO blocks in step with the CPU's virtual clock.
//
// rp2040js runs a PIO block from a real-time setTimeout loop (1000 steps per
// turn of node's event loop), unrelated to the emulated clock, and steps all
// four state machines, enabled or not. In a synchronous run that loop never
// turns, and paced runs would count encoder edges at the host's speed. Here
// its loop is disabled and the enabled machines step once per clk_sys cycle of
// the CPU (rp2040js models neither clock dividers nor delay cycles, so a
// machine executes one instruction per step) -- or, to save host time, once
// per `cyclesPerStep` cycles: the machines then run that much slower than on
// the chip, which a polling quadrature counter does not notice while its loop
// stays much shorter than the time between two edges (about 50 us here).

export function takeOverPio(rp2040) {
  for (const pio of rp2040.pio) {
    pio.run = () => {}; // no setTimeout loop
  }
  return rp2040.pio;
}

/** Steps every enabled state machine of the running blocks `cycles` times. */
export function stepPio(pios, cycles) {
  if (cycles <= 0) return;
  for (let p = 0; p < pios.length; p++) {
    const pio = pios[p];
    if (pio.stopped) continue;
    const machines = pio.machines;
    for (let c = 0; c < cycles; c++) {
      for (let m = 0; m < 4; m++) {
        if (machines[m].enabled) machines[m].step();
      }
    }
    pio.checkChangedPins();
  }
}
