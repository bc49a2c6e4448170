/* The board outside the simulator: the plant driven by a firmware that runs
 * elsewhere (botlab's board image in the RP2040 emulator, docs/firmware.md
 * "The board in the loop"), the sim then being the plant and nothing else.
 *
 * From the first botlab_sim_set_board_duties() on, the control ticks no
 * longer run the core: the duties are the board's, held (zero-order) until
 * the next call, and take effect from the current physics step boundary.
 * What else the ticks do goes on (the battery, events, the log's truth).
 * botlab_sim_reset() hands the wheels back to the core.
 *
 * What the board's pins read, botlab_sim_board_pins():
 *     encoder_counts[w] = polarity * rim distance * counts_per_m   (real, counts)
 * the raw counter of sim_encoder.h before its floor and its initial count, so
 * a board that counts quadrature edges sees floor(encoder_counts) move by
 * exactly the edges the plant's encoder makes; and the battery's terminal
 * voltage (sim_battery.h), which the board's ADC divider reads.  The fault
 * table's sensor faults act on the core's reads (sim_faults.c), not here.
 */
#ifndef BOTLAB_SIM_BOARD_H
#define BOTLAB_SIM_BOARD_H

#include "botlab/sim.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    double encoder_counts[2]; /* left, right: the raw counter as a real number, counts */
    double battery_v;         /* the battery's terminal voltage, V */
} botlab_sim_board_pins_t;

/* The H-bridge duties the board drives (its PWM and DIR pins), -1..1, as the
 * core's duty_left/duty_right: through the motors' wiring polarity to the
 * wheels.  Clamped to [-1, 1]; not finite: BOTLAB_ERR_NONFINITE, nothing
 * changes (the board is not yet outside, if it was not). */
botlab_status_t botlab_sim_set_board_duties(botlab_sim_t *sim, double duty_left, double duty_right);
void botlab_sim_board_pins(const botlab_sim_t *sim, botlab_sim_board_pins_t *pins);

#ifdef __cplusplus
}
#endif

#endif /* BOTLAB_SIM_BOARD_H */
