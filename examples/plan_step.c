/* A C planner's transition check with the footstep model: `blink export --format c --out examples/talos_step.h`
 * (from the release: add --model pipeline/model/releases/talos_step/0.4.0/talos_step.npz), then
 *     cc -std=c99 -O2 -I examples examples/plan_step.c -lm -o plan_step && ./plan_step
 * From C++, include the header the same way (its functions are static inline; no extern "C" needed). */
#include <stdio.h>
#include "talos_step.h"

int main(void)
{
    /* swing sole start and landing (x_s, y_s, x_e, y_e) in m, in the support (right) sole frame */
    const double forward[4] = {0.0, 0.17, 0.2, 0.17};
    const double through_the_leg[4] = {0.0, 0.17, 0.1, -0.05};
    printf("forward 20 cm: f_hat %+.3f, feasible %d, conservative %d\n", talos_step_f(forward),
           talos_step_feasible(forward), talos_step_feasible_conservative(forward));
    printf("through the support leg: f_hat %+.3f, feasible %d\n", talos_step_f(through_the_leg),
           talos_step_feasible(through_the_leg));
    return 0;
}
