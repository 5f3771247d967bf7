/* gfw_cam.c -- the Kaplan electrical cam (mirrors governor_fw/control/cam.py) on the bilinear
 * table of gfw_bilinear: the same operations in the same order, so the blade commands are
 * bit-identical with the Python. */
#include "gfw_cam.h"

#include <math.h>
#include <stddef.h>

gfw_status_t gfw_cam_config_check(const gfw_cam_config_t *cfg, gfw_cam_part_t *part)
{
    gfw_status_t st;
    gfw_cam_part_t bad = GFW_CAM_PART_NONE;
    uint32_t i;
    uint32_t j;
    if (cfg == NULL) {
        st = GFW_E_NULL;
    } else {
        st = gfw_bilinear_axis_check(cfg->gates, cfg->n_gates, NULL);
        bad = GFW_CAM_PART_GATES;
        if (st == GFW_OK) {
            st = gfw_bilinear_axis_check(cfg->heads, cfg->n_heads, NULL);
            bad = GFW_CAM_PART_HEADS;
        }
        if (st == GFW_OK) {
            st = gfw_bilinear_grid_check(cfg->blade, cfg->n_gates, cfg->n_heads,
                                         GFW_BILINEAR_LO_MIN, GFW_R(0.0), NULL);
            bad = GFW_CAM_PART_BLADE;
        }
        for (i = 0U; (i < cfg->n_gates) && (st == GFW_OK); i++) {
            for (j = 0U; (j < cfg->n_heads) && (st == GFW_OK); j++) {
                if (cfg->blade[i][j] > GFW_R(1.0)) {
                    st = GFW_E_RANGE;
                }
            }
        }
        if (st == GFW_OK) {
            bad = GFW_CAM_PART_NONE;
        }
    }
    if (part != NULL) {
        *part = bad;
    }
    return st;
}

gfw_status_t gfw_cam_init(gfw_cam_t *cam, const gfw_cam_config_t *cfg, gfw_cam_part_t *part)
{
    gfw_status_t st;
    if (cam == NULL) {
        st = GFW_E_NULL;
        if (part != NULL) {
            *part = GFW_CAM_PART_NONE;
        }
    } else {
        st = gfw_cam_config_check(cfg, part);
    }
    if (st == GFW_OK) {
        gfw_bilinear_t b;
        gfw_bilinear_locate(&b, cfg->gates, cfg->n_gates, cfg->heads, cfg->n_heads,
                            cfg->gates[0], GFW_R(1.0));
        cam->last = gfw_bilinear_interp(&b, cfg->blade);
        cam->table = b;
        cam->head = GFW_R(1.0);
        cam->fault = false;
        cam->clamped = false;
    }
    return st;
}

gfw_real_t gfw_cam_blade(gfw_cam_t *cam, const gfw_cam_config_t *cfg, gfw_real_t gate, gfw_real_t head)
{
    gfw_real_t out;
    if ((gate != gate) || (gate == (gfw_real_t)INFINITY) || (gate == -(gfw_real_t)INFINITY)) {
        cam->fault = true;
        out = cam->last;
    } else {
        bool fault = false;
        gfw_real_t v;
        if ((head != head) || (head == (gfw_real_t)INFINITY) || (head == -(gfw_real_t)INFINITY)) {
            head = cam->head;
            fault = true;
        } else {
            cam->head = head;
        }
        gfw_bilinear_locate(&cam->table, cfg->gates, cfg->n_gates, cfg->heads, cfg->n_heads,
                            gate, head);
        v = gfw_bilinear_interp(&cam->table, cfg->blade);
        cam->clamped = cam->table.clamped;
        cam->fault = fault;
        cam->last = v;
        out = v;
    }
    return out;
}
