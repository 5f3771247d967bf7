"""Helpers the tests and benchmarks share; test files hold only tests (docs/CONTRIBUTING.md, Tests).

alloc             assert_no_alloc: governor_fw code keeps no byte over a run (tracemalloc)
c_init            check_init_like_python: a C init refuses what the Python refuses, naming the same field
c_io_records      ctypes mirrors of the C I/O layer's records (governor_fw/c/gfw_hal_*.h, gfw_inputs.h)
fake_io_node      FakeIoNode: in-process I/O node on a python-can bus, with fault injection
fake_wall_clock   FakeWall, FakeStop: a wall clock that moves only when the test says so
ident_data        synthetic identification records (segments, run directories)
law_rig           Rig: GovernorLaw with an ideal servomotor, driven to each mode
loop_harness      run_loop: `hil-plant node` + `governor-fw run` in one private namespace
mavlink_gcs       run_gcs: the scripted ground station, run as its own process
mavlink_flood_gcs the flooding ground station, run as its own process (tests/test_mavlink_flood.py)
node_harness      Master (the SYNC master), start_node: a `hil-plant node` under test
ports             free_port: a free UDP port on the loopback
scenario_cut      cut_scenario: a shipped scenario cut to its first D seconds
unit_models       TinyUnit, LinearUnit: small unit models the law tests close the loop around
"""
