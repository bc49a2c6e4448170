// botlab._core: the private extension.  One NB_MODULE; each layer binds itself.
#include "bindings.h"

NB_MODULE(_core, m)
{
    m.doc() = "botlab's compiled core (C11 firmware logic) and simulator";
    bind_core(m);  // binds the types drive's config holds (calibration lines)
    bind_drive(m); // before firmware's config, which holds a drive config
    bind_gyro(m);
    bind_firmware(m); // after every module whose config it holds
    bind_path(m);
    bind_plan(m); // after path's follower and maneuver config, which its steps hold
    bind_mbot(m);
    bind_mbot_board(m);
#ifdef BOTLAB_HAVE_SIM
    bind_sim(m);
#endif
}
