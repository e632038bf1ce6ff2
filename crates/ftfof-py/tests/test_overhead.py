"""The binding's overhead: Problem.evaluate from Python within 10 % of the same call in Rust
(bench/overhead.py; the figure is printed by python/test.sh)."""

import importlib.util
import pathlib

spec = importlib.util.spec_from_file_location(
    "overhead", pathlib.Path(__file__).resolve().parents[1] / "bench" / "overhead.py"
)
overhead = importlib.util.module_from_spec(spec)
spec.loader.exec_module(overhead)


def test_evaluate_from_python_costs_within_10_percent_of_rust(tmp_path):
    problem = overhead.make_problem(tmp_path)
    py, rs = overhead.measure(problem, rows=200, reps=25)
    assert py <= 1.10 * rs, f"Python {py * 1e3:.2f} ms vs Rust {rs * 1e3:.2f} ms"
