/* PIL harness main: runs the generated float controller (through pil_binding.h) on the samples of
 * pil.in and writes pil.out, both in the working directory (semihosting file I/O on the target, plain
 * stdio on the host build of the same sources).
 *
 * pil.in:  uint32 magic "PIL1", uint32 mode, uint32 n, then n float32 samples (little endian)
 *          mode 0 (open loop): the samples are errors e; mode 1 (closed loop): references r.
 * pil.out: the same three words, then per sample: mode 0 the command u; mode 1 the pair (e, u).
 * Exit status: 0 done, 2 bad input or I/O error. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "pil_binding.h" /* generated: pil_state, pil_init, pil_step of the controller under test */
#include "plant.h"

#define PIL_MAGIC 0x314C4950u /* "PIL1" */
#define PIL_MODE_OPEN 0u
#define PIL_MODE_LOOP 1u
#define PIL_BUFFER 16384u

/* the harness exchanges float32: the controller must be the float build */
typedef char pil_real_is_float[(sizeof(pil_real) == sizeof(float)) ? 1 : -1];

static int put_float(FILE *f, float v)
{
    return fwrite(&v, sizeof v, 1u, f) == 1u;
}

int main(void)
{
    uint32_t head[3];
    uint32_t k;
    int ok = 1;
    FILE *in = fopen("pil.in", "rb");
    FILE *out = fopen("pil.out", "wb");
    pil_state s;
    pil_plant p;

    if (in == NULL || out == NULL) {
        return 2;
    }
    (void)setvbuf(in, NULL, _IOFBF, PIL_BUFFER);
    (void)setvbuf(out, NULL, _IOFBF, PIL_BUFFER);
    if (fread(head, sizeof head[0], 3u, in) != 3u || head[0] != PIL_MAGIC
        || (head[1] != PIL_MODE_OPEN && head[1] != PIL_MODE_LOOP)) {
        return 2;
    }
    ok = fwrite(head, sizeof head[0], 3u, out) == 3u;
    pil_init(&s);
    pil_plant_init(&p);
    for (k = 0u; ok && k < head[2]; ++k) {
        float sample;
        if (fread(&sample, sizeof sample, 1u, in) != 1u) {
            ok = 0;
        } else if (head[1] == PIL_MODE_OPEN) {
            ok = put_float(out, (float)pil_step(&s, (pil_real)sample));
        } else {
            const float e = sample - pil_plant_output(&p);
            const float u = (float)pil_step(&s, (pil_real)e);
            pil_plant_step(&p, u);
            ok = put_float(out, e) && put_float(out, u);
        }
    }
    if (fclose(out) != 0) {
        ok = 0;
    }
    (void)fclose(in);
    return ok ? 0 : 2;
}
