"""Every C file of the firmware (governor_fw/c/*.c and the generated gen/*.c) compiles and links
into ONE shared library, with every header included into one translation unit: two rooms that
define the same function, or headers that define the same type or macro, cannot both be linked
into one firmware, and this test fails naming the symbol (the linker's "multiple definition")."""
from __future__ import annotations

import ctypes as C

from tests.support.c_build import C_DIR, STRICT_WARNINGS, build_shared

SOURCES = sorted(C_DIR.glob("*.c")) + sorted((C_DIR / "gen").glob("*.c"))
HEADERS = sorted(C_DIR.glob("*.h")) + sorted((C_DIR / "gen").glob("*.h"))
# the rooms the law tick's identification test and self-tuning governor use
TUNE_FUNCTIONS = (
    "gfw_prbs_field_name", "gfw_prbs_construct", "gfw_prbs_period_bits", "gfw_prbs_check", "gfw_prbs_init",
    "gfw_prbs_reset", "gfw_prbs_step", "gfw_prbs_copy",
    "gfw_rls_field_name", "gfw_rls_construct", "gfw_rls_check", "gfw_rls_init", "gfw_rls_reset", "gfw_rls_trace",
    "gfw_rls_step",
    "gfw_tuning_field_name", "gfw_tuning_power_loop_gain", "gfw_tuning_power_pi_gains",
    "gfw_tuning_power_model_of_linearization",
    "gfw_selftune_field_name", "gfw_selftune_construct", "gfw_selftune_configure", "gfw_selftune_configure_prbs",
    "gfw_selftune_reset", "gfw_selftune_idle", "gfw_selftune_tick",
    "gfw_ident_field_name", "gfw_ident_construct", "gfw_ident_configure", "gfw_ident_reset", "gfw_ident_command",
    "gfw_ident_busy", "gfw_ident_tick", "gfw_ident_gate",
    # the derivative on measurement of the double PID kernels
    "gpid_pos_init_dm", "gpid_pos_step_dm", "gpid_inc_init_dm", "gpid_inc_step_dm", "gpid_pse_init_dm",
    "gpid_pse_step_dm",
)
# the law tick (gfw_law)
LAW_FUNCTIONS = ("gfw_law_init", "gfw_law_reset", "gfw_law_reconfigure", "gfw_law_reconfigure_pending",
                 "gfw_law_step")
# the application (gfw_app): boot, the cycle and its phases, the ISR entries, the views
APP_FUNCTIONS = ("gfw_app_load_params", "gfw_app_init", "gfw_app_error_text", "gfw_app_boot", "gfw_app_shutdown",
                 "gfw_app_stop", "gfw_app_cycle", "gfw_app_start_tick", "gfw_app_wait_inputs",
                 "gfw_app_control_task", "gfw_app_background", "gfw_app_rx", "gfw_app_own_rx",
                 "gfw_app_watchdog_timer", "gfw_app_post", "gfw_app_set_params", "gfw_app_set_store_faults",
                 "gfw_app_take_store_reset", "gfw_app_status", "gfw_app_snapshot", "gfw_app_law_inputs",
                 "gfw_app_law_outputs", "gfw_app_selftune", "gfw_app_layout")


def test_every_c_file_links_into_one_firmware(tmp_path):
    assert {p.name for p in SOURCES} >= {"gfw_bilinear.c", "gfw_cam.c", "gfw_adaptive.c",
                                         "gfw_config.c", "governor_can.c"}
    headers = tmp_path / "all_headers.c"
    headers.write_text("".join(f'#include "{h.relative_to(C_DIR).as_posix()}"\n' for h in HEADERS)
                       + "int gfw_test_all_headers(void) { return 0; }\n")
    lib = build_shared(tmp_path, [str(p) for p in SOURCES] + [str(headers)], "gfw_firmware",
                       extra=STRICT_WARNINGS)
    # one home each: the bilinear table of the cam and of the adaptive table is gfw_bilinear's
    for name in ("gfw_bilinear_locate", "gfw_bilinear_interp", "gfw_bilinear_axis_check",
                 "gfw_bilinear_grid_check", "gfw_cam_blade", "gfw_adaptive_validate",
                 "gfw_config_validate", "gfw_test_all_headers", *TUNE_FUNCTIONS, *LAW_FUNCTIONS, *APP_FUNCTIONS,
                 # the output stage (D/A, DO, RPDO1/2)
                 "gfw_out_init", "gfw_out_field_name", "gfw_out_write", "gfw_out_pack",
                 "gfw_out_force_safe_state", "gfw_out_send",
                 # the HAL record's check
                 "gfw_hal_complete",
                 # the build rules' self-test
                 "gfw_platform_check", "gfw_platform_rule_name",
                 # the nonvolatile parameter image and the boot fallback
                 "gfw_param_def", "gfw_param_find", "gfw_crc32", "gfw_params_canon", "gfw_real_from_binary64", "gfw_param_check",
                 "gfw_params_defaults", "gfw_eeprom_check", "gfw_params_load", "gfw_params_boot_revert",
                 "gfw_param_rule_message",
                 # the parameter mapping: values -> the law's configuration, the boot fallback, the hal settings
                 "gfw_mapping_law", "gfw_mapping_law_rebase", "gfw_mapping_boot", "gfw_mapping_field_name",
                 "gfw_mapping_settings",
                 # supervision: faults, trips, resets, the watchdog ISR
                 "gfw_sup_init", "gfw_sup_field_name", "gfw_sup_input_miss_ticks", "gfw_sup_input_set",
                 "gfw_sup_supervise", "gfw_sup_operator_reset", "gfw_sup_plant_events", "gfw_sup_trip",
                 "gfw_sup_watchdog_isr", "gfw_sup_acknowledge_store_faults"):
        assert isinstance(getattr(lib, name), C._CFuncPtr), name
