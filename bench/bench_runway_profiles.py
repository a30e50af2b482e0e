"""Runway profiles (issue 15): synthesised vs measured tracks, and the Boeing Bump Index, side by side.

  evaluate   (Z, Z', Z'') of one track over a 15 s run at 1 ms and at 0.1 ms (80 m/s), and one
             scalar sample as a live node takes per tick: a 1000-component sum of cosines
             (TrackProfile, Eq. 2) vs a measured file resampled on a grid (SampledTrack)
  build      reading the resampled grid from 3 km of survey at 0.25 m (band_limited_track)
  BBI        boeing_bump_index of one track at the 0.25 m survey interval, 600 m / 2 km / 5 km
About 1 minute. Figures go in bench/README.md ("Runway profiles").
"""

from __future__ import annotations

import time

import numpy as np

from nlg_sim_pkg.core.bump_index import boeing_bump_index
from nlg_sim_pkg.core.runway import RunwayProfile, psd_for_class
from nlg_sim_pkg.core.sampled_track import band_limited_track


def best_of(repeats: int, work) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        work()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    psd = psd_for_class("iso8608-C", 2.0)
    synthesised = RunwayProfile.from_seed(psd, 0.3, seed=1).left
    survey = synthesised.elevation(np.arange(12001) * 0.25)  # 3 km at 0.25 m
    build = best_of(3, lambda: band_limited_track(survey, 0.25, 2.0))
    measured = band_limited_track(survey, 0.25, 2.0)
    print(f"band_limited_track, 3 km at 0.25 m: {build * 1e3:.1f} ms ({measured.derivatives.shape[1]} grid points)")
    print(f"{'evaluate':34s} {'sum of cosines':>16s} {'sampled grid':>16s} {'ratio':>8s}")
    for label, count in (("15 s at 1 ms, 80 m/s (15001 x)", 15001), ("15 s at 0.1 ms, 80 m/s (150001 x)", 150001)):
        x = np.linspace(0.0, 1200.0, count)
        analytic = best_of(2, lambda x=x: synthesised.evaluate(x))
        sampled = best_of(2, lambda x=x: measured.evaluate(x))
        print(f"{label:34s} {analytic * 1e3:13.1f} ms {sampled * 1e3:13.1f} ms {analytic / sampled:7.0f}x")
    scalar_analytic = best_of(2000, lambda: synthesised.evaluate(512.3)) * 1e6
    scalar_sampled = best_of(2000, lambda: measured.evaluate(512.3)) * 1e6
    print(f"{'one scalar sample (a node tick)':34s} {scalar_analytic:13.1f} µs {scalar_sampled:13.1f} µs "
          f"{scalar_analytic / scalar_sampled:7.1f}x")
    for length in (600.0, 2000.0, 5000.0):
        z = synthesised.elevation(np.arange(int(length / 0.25) + 1) * 0.25)
        elapsed = best_of(1, lambda z=z: boeing_bump_index(z, 0.25))
        print(f"boeing_bump_index, {length:6.0f} m at 0.25 m: {elapsed:6.2f} s")


if __name__ == "__main__":
    main()
