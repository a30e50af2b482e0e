"""Time of a set-up re-run when nothing changed (the README promises well under 5 s).

Run by `make bench` after `make setup`, so the venv is up to date: each run only hashes the
inputs and compares stamps.  Prints the median and the worst of 5 runs.
"""
import pathlib
import statistics
import subprocess
import time

SETUP = pathlib.Path(__file__).resolve().parents[1] / 'scripts' / 'setup.sh'


def main():
    times = []
    for _ in range(5):
        start = time.perf_counter()
        out = subprocess.run(['bash', str(SETUP)], capture_output=True, text=True, check=True).stdout
        times.append(time.perf_counter() - start)
        if 'up to date' not in out:
            raise SystemExit(f'set-up did work instead of a no-op re-run: {out.strip()}')
    print(f'set-up re-run (nothing changed): median {statistics.median(times):.3f} s, '
          f'worst {max(times):.3f} s of {len(times)}; budget 5 s')


if __name__ == '__main__':
    main()
