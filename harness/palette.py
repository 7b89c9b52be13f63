"""One colour per algorithm, shared by the report's figures and the cells' Rerun recordings, so
a variant reads the same everywhere. The thesis draws the standard algorithm in blue; the rest
is a colour-blind-safe palette."""

from __future__ import annotations

ALGORITHM_COLORS = {
    "td3": "#1f77b4",
    "btd3": "#ff7f0e",
    "ubtd3": "#2ca02c",
    "td3bc": "#d62728",
    "bc": "#9467bd",
}
EXTRA_COLORS = ("#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf", "#393b79")
SUCCESS_RGB, FAILURE_RGB = (40, 170, 80), (220, 90, 40)  # test-episode paths in the recordings


def rgb(hex_color: str) -> tuple[int, int, int]:
    h = hex_color.lstrip("#")
    return int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16)


def algorithm_color(algorithm: str) -> str:
    """An algorithm's colour; one not listed gets a fixed one from the extra palette by its name."""
    if algorithm in ALGORITHM_COLORS:
        return ALGORITHM_COLORS[algorithm]
    return EXTRA_COLORS[sum(algorithm.encode()) % len(EXTRA_COLORS)]
