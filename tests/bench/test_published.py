"""MinAtar's published curves as numbers (``saac.eval.published``): read at the grid, linear
between, nothing outside the figure or next to a hidden point, bad input named; and the report's
table that puts them beside a folder's Table 2 Avg at the folder's frames, MinAtar envs only."""

from __future__ import annotations

import pytest

from saac.bench import from_preset
from saac.bench.report import published_table
from saac.eval.published import CURVES, FRAMES, MINATAR_PUBLISHED, minatar_game, published_at

GAMES = ("Seaquest", "Breakout", "Asterix", "Freeway", "SpaceInvaders")


def test_every_game_has_every_curve_at_every_read_frame():
    assert tuple(MINATAR_PUBLISHED) == GAMES
    assert FRAMES[0] == 100_000 and FRAMES[-1] == 5_000_000 and len(FRAMES) == 50
    for game in GAMES:
        assert tuple(MINATAR_PUBLISHED[game]) == CURVES
        for curve, values in MINATAR_PUBLISHED[game].items():
            assert len(values) == len(FRAMES), (game, curve)
            assert all(v is None or 0.0 <= v <= 200.0 for v in values)
            assert values[-1] is not None  # every curve is visible at the end of the figure


def test_published_at_reads_the_grid_interpolates_between_and_refuses_what_it_cannot_read():
    dqn = MINATAR_PUBLISHED["Breakout"]["DQN"]
    assert published_at("Breakout", 2_000_000)["DQN"] == dqn[19]
    assert published_at("Breakout", 250_000)["DQN"] == pytest.approx((dqn[1] + dqn[2]) / 2, abs=0.01)
    assert published_at("Breakout", 5_000_000)["DQN"] == dqn[-1]
    assert all(v is None for v in published_at("Breakout", 50_000).values())  # before the first read point
    assert all(v is None for v in published_at("Breakout", 6_000_000).values())  # past the figure
    # a point another curve hides: None at it and between it and its neighbours, the neighbours themselves read
    hidden = MINATAR_PUBLISHED["Asterix"]["AC(0.8)"]
    i = max(k for k, v in enumerate(hidden) if v is None)
    assert published_at("Asterix", FRAMES[i])["AC(0.8)"] is None
    assert published_at("Asterix", FRAMES[i] + 50_000)["AC(0.8)"] is None
    assert published_at("Asterix", FRAMES[i + 1])["AC(0.8)"] == hidden[i + 1]
    with pytest.raises(ValueError, match="game must be one of Seaquest, Breakout"):
        published_at("Pong", 1_000_000)
    with pytest.raises(ValueError, match="frames must be a non-negative int"):
        published_at("Breakout", -1)
    with pytest.raises(ValueError, match="frames must be a non-negative int"):
        published_at("Breakout", 2.5e6)  # type: ignore[arg-type]
    assert minatar_game("saac/MinAtar-SpaceInvaders-v0") == "SpaceInvaders"
    assert minatar_game("saac/Seaquest-v0") is None and minatar_game("saac/MinAtar-Pong-v0") is None


def test_the_report_table_puts_the_published_values_at_the_folders_frames_beside_table_2():
    cfg = from_preset("minatar-study", envs=["saac/MinAtar-Breakout-v0", "saac/CueRecall-v0"], models=["A3C-LSTM", "SA3C"])
    rows2 = [
        {"env": "saac/MinAtar-Breakout-v0", "model": "A3C-LSTM", "runs": 3, "avg_mean": 21.06},
        {"env": "saac/MinAtar-Breakout-v0", "model": "SA3C", "runs": 2, "avg_mean": 24.9},
        {"env": "saac/CueRecall-v0", "model": "A3C-LSTM", "runs": 3, "avg_mean": 0.5},
    ]
    text, rows = published_table(cfg, rows2)
    theirs = published_at("Breakout", cfg.for_env("saac/MinAtar-Breakout-v0").total_frames)
    assert cfg.for_env("saac/MinAtar-Breakout-v0").total_frames == 2_000_000
    want = "| saac/MinAtar-Breakout-v0 | 2,000,000 | 21.06 (3) | 24.90 (2) | " + " | ".join(f"{theirs[c]:.1f}" for c in CURVES)
    assert want in text
    assert "CueRecall" not in text  # only MinAtar games have a published curve
    assert {(r["source"], r["model"]) for r in rows} == {("saac (Table 2 Avg)", "A3C-LSTM"), ("saac (Table 2 Avg)", "SA3C")} | {
        ("published", c) for c in CURVES
    }
    assert published_table(cfg, [r for r in rows2 if "CueRecall" in r["env"]]) == ("", [])
