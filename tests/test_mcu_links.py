"""scripts/mcu_links.py: the float32 build of the whole C firmware for the Cortex-M4F references no
soft-double helper (__aeabi_d*), and the check finds one when a source has a double operation."""
from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import mcu_links  # noqa: E402

pytestmark = pytest.mark.skipif(shutil.which(mcu_links.CC) is None or shutil.which(mcu_links.NM) is None,
                                reason="no arm-none-eabi-gcc / -nm (make mcu-sysdeps)")


def test_the_m4f_float32_build_references_no_double_helper(tmp_path):
    objects = mcu_links.build_float32_m4f(tmp_path)
    assert len(objects) == len(mcu_links.sources()) >= 30
    assert mcu_links.double_helpers(objects) == {}


def test_a_double_operation_is_found(tmp_path):
    src = tmp_path / "uses_double.c"
    # an explicit double multiply and compare: soft-double helpers on the M4F (no -Wdouble-promotion error)
    src.write_text("#include <stdbool.h>\nbool over(double a, double b) { return (a * b) > 1.0; }\n")
    found = mcu_links.double_helpers(mcu_links.build_float32_m4f(tmp_path / "o", [src]))
    assert found == {"uses_double.o": ["__aeabi_dcmpgt", "__aeabi_dmul"]}


def test_a_float_promoted_to_double_does_not_compile(tmp_path):
    src = tmp_path / "promotes.c"
    src.write_text("float twice(float a) { return a * 2.0; }\n")
    with pytest.raises(mcu_links.LinkCheckError, match="promotes.c"):
        mcu_links.build_float32_m4f(tmp_path / "o", [src])
