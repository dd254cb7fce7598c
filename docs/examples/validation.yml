# A GitHub Actions workflow that keeps a robot's reduced-model verdicts under CI (docs/ci.md).
# It installs diffdrive-validation from its pinned constraints, runs the quick study on your robot,
# gates it against a baseline study committed in your repository, shows the gate's JUnit file as
# test results (mikepenz/action-junit-report) and uploads the report, the recordings and the JUnit
# file. tests/test_ci_workflow.py runs exactly these `run:` commands.
name: diffdrive-validation

on:
  push:
  pull_request:

jobs:
  validate:
    runs-on: ubuntu-latest
    timeout-minutes: 30
    permissions:
      contents: read
      checks: write                        # the JUnit reporter's check run (not granted to forks' PRs)
    env:
      NUMBA_CACHE_DIR: .numba-cache        # the compiled kernels, cached across runs
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        id: python
        with:
          python-version: "3.11"
      - uses: actions/cache@v4
        with:
          path: |
            .venv
            .numba-cache
          # the exact Python (the venv links to it, numba compiles for it) and the pinned constraints
          key: diffdrive-${{ runner.os }}-py${{ steps.python.outputs.python-version }}-${{ hashFiles('constraints.txt', 'pyproject.toml') }}
      - name: Install (from the pinned constraints; skipped when the cached venv has it)
        run: test -x .venv/bin/diffdrive || (python3 -m venv .venv && .venv/bin/pip install -q -c constraints.txt -e .)
      - name: Quick study on our robot
        run: .venv/bin/diffdrive study --quick --params robots/our_robot.toml --out runs/ci
      - name: Gate against the committed baseline
        run: .venv/bin/diffdrive check runs/ci --baseline baseline/study --junit runs/ci-junit.xml
      - name: Show the gate's questions as test results
        if: always()
        uses: mikepenz/action-junit-report@v4
        with:
          report_paths: runs/ci-junit.xml
          check_name: diffdrive check
          include_passed: true
      - name: Upload the report, the recordings and the JUnit file
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: validation
          path: |
            runs/ci/report.html
            runs/ci/report.md
            runs/ci/figures/
            runs/ci/recordings/
            runs/ci-junit.xml
