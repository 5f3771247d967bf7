/* gfw_mapping.h -- mirrors governor_fw/params/mapping.py (governor_config), governor_fw/params/boot.py
 * (boot_config) and the parameter part of governor_fw/settings.py (FirmwareSettings.apply_params):
 * the parameter values -> the records the firmware's rooms are configured from.
 *
 *   gfw_mapping_law      values -> the control law's configuration (GovernorConfig), validated
 *   gfw_mapping_boot     boot_config: values the law refuses at this period go back to defaults
 *   gfw_mapping_settings values -> the hal / kernel settings (A/D and D/A spans, capture clock,
 *                        rated frequency, input window, IN_MISS_S, the realtime peer timeout)
 *
 * Which parameter feeds which field is the table's (governor_fw/params/table.py: target + field);
 * the assignments are generated from it into gfw_params_table.h (GFW_PARAM_GOVERNOR_FIELDS_INIT),
 * so the table keeps one home. Configuration time only (boot, and the background for a live
 * parameter change): never in the control tick. No malloc, no globals; a refused call writes
 * nothing of its output record.
 */
#ifndef GFW_MAPPING_H
#define GFW_MAPPING_H

#include "gfw_adaptive.h"
#include "gfw_cam.h"
#include "gfw_conditioning.h"
#include "gfw_config.h"
#include "gfw_output_stage.h"
#include "gfw_params_image.h"
#include "gfw_types.h"

/* The law's configuration with the storage its table and cam pointers point into (the law keeps
 * those pointers: the record must outlive the law, or the reconfiguration that replaced it). */
typedef struct {
    gfw_config_t law;              /* law.adaptive_table -> &adaptive; law.cam -> &cam or NULL (CAM off) */
    gfw_adaptive_cfg_t adaptive;   /* ADT_* (always built, as the Python builds the table) */
    gfw_cam_config_t cam;          /* CAM_* (law.cam NULL when the CAM parameter is 0) */
} gfw_law_params_t;

/* mapping.governor_config(values, period): every target="governor" parameter into its field (bools
 * as value != 0, ints truncated as the Python's int()), the ADT_* / CAM_* grids, then
 * gfw_config_validate. GFW_OK; GFW_E_NULL; the validation's GFW_E_* with *field (may be NULL) the
 * field the Python's ConfigFieldError names, or GFW_CFG_ADAPTIVE_TABLE / GFW_CFG_CAM (the Python's
 * table / cam constructors' ValueError, which names no ConfigFieldError field), or GFW_E_NOT_FINITE
 * with GFW_CFG_NONE (an int parameter's value is NaN or +-inf: the Python's int() raises, naming no
 * field; checked before the table, as the Python's loop does); *out untouched on error. An int value
 * beyond int32 saturates (the law's range checks then refuse it naming the field, as the Python's
 * unbounded int). The cam's storage holds the CAM_* values whether CAM is on or not. After it,
 * out->law's pointers point into *out (copying the record needs gfw_mapping_law_rebase). */
gfw_status_t gfw_mapping_law(gfw_law_params_t *out, const gfw_real_t values[GFW_PARAM_COUNT], gfw_real_t period,
                             gfw_config_field_t *field);

/* Point out->law.adaptive_table / .cam at *out's own storage again (after a struct copy). */
void gfw_mapping_law_rebase(gfw_law_params_t *out);

/* boot.py boot_config(store, period): gfw_mapping_law on p->value; when refused, revert with
 * gfw_params_boot_revert (the refused field, each field once, then every saved governor value) and
 * retry. GFW_OK with *out built (p may have reverted values and FAULT_EEPROM_INVALID);
 * GFW_E_RANGE: the period itself is refused (*field = GFW_CFG_PERIOD); GFW_E_STATE: the defaults
 * are refused (*field names the field); *out untouched on error. Boot time. */
gfw_status_t gfw_mapping_boot(gfw_law_params_t *out, gfw_params_t *p, gfw_real_t period, gfw_config_field_t *field);

/* The hal / kernel parameters the firmware's rooms take (FirmwareSettings.apply_params). */
typedef struct {
    gfw_cond_cfg_t cond;       /* AI_* spans, FCAP_CLOCK_HZ, RATED_HZ; blade_used = cam configured */
    gfw_out_cfg_t out;         /* AO_* spans */
    gfw_real_t input_window;       /* s, IN_WINDOW_MS / 1000 (realtime input window before the T/2 clamp) */
    gfw_real_t input_miss_time;    /* s, IN_MISS_S */
    gfw_real_t peer_timeout;       /* s, PEER_HB_MS / 1000: the realtime plant and heartbeat timeout */
} gfw_hw_settings_t;

/* The refusal of gfw_mapping_settings: the first span whose 4 mA / 20 mA values are not finite or
 * equal, in apply_params' order (AI gate, blade, power, head, AO gate, blade), as the Python's
 * "AI_GATE_4MA / AI_GATE_20MA (...): ..." names it. */
typedef enum {
    GFW_MAP_FIELD_NONE = 0,
    GFW_MAP_FIELD_AI_GATE,
    GFW_MAP_FIELD_AI_BLADE,
    GFW_MAP_FIELD_AI_POWER,
    GFW_MAP_FIELD_AI_HEAD,
    GFW_MAP_FIELD_AO_GATE,
    GFW_MAP_FIELD_AO_BLADE
} gfw_mapping_field_t;

/* "AI_GATE", ... "AO_BLADE" (the parameters' prefix), "" for NONE or an unknown value. */
const char *gfw_mapping_field_name(gfw_mapping_field_t field);

/* values -> *s (blade_used: whether the cam is configured, run_cli's rule). GFW_OK; GFW_E_NULL;
 * GFW_E_RANGE with *field (may be NULL) naming the span; *s untouched on error. Boot time. */
gfw_status_t gfw_mapping_settings(gfw_hw_settings_t *s, const gfw_real_t values[GFW_PARAM_COUNT], bool blade_used,
                                  gfw_mapping_field_t *field);

#endif /* GFW_MAPPING_H */
