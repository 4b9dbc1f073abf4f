"""Benchmark of the theory engine; the same table as `mcvesicle bench`."""

from mcvesicle.bench import run_benchmarks

if __name__ == "__main__":
    print(run_benchmarks())
