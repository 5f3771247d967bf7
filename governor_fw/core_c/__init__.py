"""The ctypes core: the C firmware application (governor_fw/c/) in the Python firmware's control path
(``governor-fw run --core c``): library.py builds and loads it, records.py mirrors its records,
board.py is the HAL made of the Python drivers, firmware.py the firmware image that runs it."""
