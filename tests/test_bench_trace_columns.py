"""trace.csv's columns: the bench's statement of the firmware's trace header is the firmware's,
the merge gives the golden default run's header, and README.md lists exactly these."""
import gzip
import re
from pathlib import Path

from governor_fw import trace as fw_trace
from hil.bench import trace_columns as TC
from hil.node.cycle import TRACE_COLUMNS as PLANT_COLUMNS

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "golden" / "default_run_30s_trace.csv.gz"


def test_the_benchs_firmware_columns_are_the_firmwares_trace_header():
    assert TC.FIRMWARE_COLUMNS == tuple(c[0] for c in fw_trace.TRACE_TABLE)
    assert TC.SELFTUNE_COLUMNS == tuple(c[0] for c in fw_trace.SELFTUNE_TABLE)
    assert TC.PLANT_COLUMNS == PLANT_COLUMNS


def test_the_merged_columns_are_the_golden_default_runs_header():
    with gzip.open(GOLDEN, "rt", encoding="utf-8") as fh:
        header = tuple(fh.readline().strip().split(","))
    assert TC.columns() == header
    assert header.index("gate_cmd") + 1 == 16 and header.index("mode") + 1 == 37   # 1-based, as a spreadsheet counts
    assert "blade_cam" in header                                                    # in every run, not only Kaplan
    assert not any(name.startswith("fw_fw_") for name in header)
    assert "fw_events" in header and "supervision_events" in header


def test_optional_columns():
    assert TC.columns(selftune=True)[-len(TC.SELFTUNE_COLUMNS):] == TC.SELFTUNE_COLUMNS
    assert TC.columns(kaplan=True)[-1] == "blade_cam_error"
    assert len(set(TC.columns(selftune=True, kaplan=True))) == len(TC.columns(selftune=True, kaplan=True))


def test_readme_lists_the_columns_in_order():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"<!-- trace.csv columns: begin -->\n```\n(.*?)```\n<!-- trace.csv columns: end -->", text, re.S)
    assert block, "README.md: the trace.csv column block is missing"
    listed = tuple(name.strip() for name in block.group(1).replace("\n", " ").split(",") if name.strip())
    assert listed == TC.columns(), "README.md's trace.csv column list differs from the code's"
    stune = re.search(r"appends\s+`(stune_state.*?)`", text, re.S).group(1)
    assert tuple(n.strip() for n in stune.replace("\n", " ").split(",")) == TC.SELFTUNE_COLUMNS
