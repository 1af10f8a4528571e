/* x(k+1) = Ad x(k) + Bd u(k) in float, each row summed left to right (the host's float32 check repeats
 * this order; build with -ffp-contract=off so that no product is fused into an addition). */
#include "plant.h"

void pil_plant_init(pil_plant *p)
{
    int i;
    for (i = 0; i < PIL_PLANT_N; ++i) {
        p->x[i] = 0.0f;
    }
}

float pil_plant_output(const pil_plant *p)
{
    return p->x[0];
}

void pil_plant_step(pil_plant *p, float u)
{
    float xn[PIL_PLANT_N];
    int i;
    int j;
    for (i = 0; i < PIL_PLANT_N; ++i) {
        float acc = pil_plant_ad[i][0] * p->x[0];
        for (j = 1; j < PIL_PLANT_N; ++j) {
            acc = acc + pil_plant_ad[i][j] * p->x[j];
        }
        xn[i] = acc + pil_plant_bd[i] * u;
    }
    for (i = 0; i < PIL_PLANT_N; ++i) {
        p->x[i] = xn[i];
    }
}
