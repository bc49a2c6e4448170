/* A plan in the simulator's loop: the core's plan runner (plan.h), which
 * is also the link host's and the board image's, stepped inside
 * botlab_sim_run_plan() so a whole experiment is one C call.  It does what
 * a host program on the MBot does, and nothing more: at each control tick
 * sim_plan.c gives the runner the firmware's odometry from that tick and
 * sends the commands it returns into the firmware, which takes them at its
 * next tick; on a WAIT tick (keep_last) it re-sends the firmware's last
 * command, if it has one, as a streaming host does.  The results and the
 * follower trace are the runner's own (plan.h). */
#ifndef BOTLAB_SIM_PLAN_H
#define BOTLAB_SIM_PLAN_H

#include "botlab/plan.h"

#endif /* BOTLAB_SIM_PLAN_H */
