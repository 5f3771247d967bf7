"""The link's counters (one record shared by its parts) and the drop sums (docs/MAVLINK.md)."""

from __future__ import annotations

COUNTER_NAMES = (
    "rx_packets", "rx_malformed", "rx_foreign", "rx_unsigned_refused", "tx_packets", "tx_dropped",
    "tx_socket_errors", "param_set_accepted", "param_set_refused", "commands_accepted",
    "commands_refused", "status_dropped", "reply_dropped", "refusal_dropped", "rx_excess_dropped",
    "rx_overflow", "rx_deferred", "tx_no_peer", "rx_budget_passes", "eeprom_save_requests", "eeprom_saves_coalesced")


def new_counters() -> dict[str, int]:
    """All counters at 0 (allocated once, at init)."""
    return dict.fromkeys(COUNTER_NAMES, 0)


def dropped(c: dict[str, int]) -> tuple[int, int]:
    """(received packets or datagrams dropped, packets not sent) since boot."""
    rx = c["rx_excess_dropped"] + c["rx_overflow"] + c["rx_malformed"]
    tx = c["tx_dropped"] + c["status_dropped"] + c["reply_dropped"] + c["refusal_dropped"]
    return rx, tx
