/* The board outside the simulator (sim_board.h). */
#include "botlab/sim_board.h"
#include "sim_internal.h"

#include <stddef.h>

#include <math.h>

static double clamp_unit(double d)
{
    return d > 1.0 ? 1.0 : (d < -1.0 ? -1.0 : d);
}

botlab_status_t botlab_sim_set_board_duties(botlab_sim_t *sim, double duty_left, double duty_right)
{
    if (sim == NULL) {
        return BOTLAB_ERR_NULL;
    }
    if (!isfinite(duty_left) || !isfinite(duty_right)) {
        return BOTLAB_ERR_NONFINITE;
    }
    sim->board_outside = true;
    sim->duty[LEFT] = clamp_unit(duty_left) * (double)sim->cfg.left_motor.polarity;
    sim->duty[RIGHT] = clamp_unit(duty_right) * (double)sim->cfg.right_motor.polarity;
    return BOTLAB_OK;
}

void botlab_sim_board_pins(const botlab_sim_t *sim, botlab_sim_board_pins_t *pins)
{
    int w;
    for (w = 0; w < 2; ++w) {
        const botlab_sim_encoder_t *enc = &sim->encoder[w];
        pins->encoder_counts[w] = (double)enc->cfg.polarity * enc->distance_m * enc->counts_per_m;
    }
    pins->battery_v = sim->battery.terminal_v;
}
