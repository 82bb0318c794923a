stages:
  ingest:
    cmd: python -m pipeline ingest --raw data/raw --params params.yaml --out data/processed/table1.parquet
    deps:
      - data/raw
      # the stage's import closure (tests/unit/test_architecture.py holds it)
      - pipeline/__init__.py
      - pipeline/__main__.py
      - pipeline/cli.py
      - pipeline/errors.py
      - pipeline/io.py
      - pipeline/stages/__init__.py
      - pipeline/stages/ingest.py
      - pipeline/coefficients.py
      - pipeline/drag_table.py
      - pipeline/model
      - pipeline/params.py
      - pipeline/physics
      - pipeline/testdata
    params:
      - testdata
    outs:
      - data/processed/table1.parquet

  calibrate:
    cmd: >-
      python -m pipeline calibrate --table data/processed/table1.parquet --params params.yaml
      --out metrics/calibration.json --figure outputs/calibration/calibration.png
    deps:
      - data/processed/table1.parquet
      - data/coefficients/drag_coefficients.csv
      - data/coefficients/drag_coefficients.meta.yaml
      # the stage's import closure (tests/unit/test_architecture.py holds it)
      - pipeline/__init__.py
      - pipeline/__main__.py
      - pipeline/cli.py
      - pipeline/errors.py
      - pipeline/io.py
      - pipeline/stages/__init__.py
      - pipeline/stages/calibrate.py
      - pipeline/analysis
      - pipeline/coefficients.py
      - pipeline/drag_table.py
      - pipeline/contracts
      - pipeline/model
      - pipeline/params.py
      - pipeline/stats
    params:
      - calibration
    outs:
      - outputs/calibration/calibration.png
      # read by the stages after it, not compared across runs: a plain output (in git)
      - metrics/calibration.json:
          cache: false

  compare:
    cmd: >-
      python -m pipeline compare --table data/processed/table1.parquet
      --calibration metrics/calibration.json --params params.yaml --out outputs/compare
      --metrics metrics/comparison.json --model-form metrics/model_form.json
    deps:
      - data/processed/table1.parquet
      - metrics/calibration.json
      - data/coefficients/drag_coefficients.csv
      - data/coefficients/drag_coefficients.meta.yaml
      # the stage's import closure (tests/unit/test_architecture.py holds it)
      - pipeline/__init__.py
      - pipeline/__main__.py
      - pipeline/cli.py
      - pipeline/errors.py
      - pipeline/io.py
      - pipeline/stages/__init__.py
      - pipeline/stages/compare.py
      - pipeline/analysis
      - pipeline/coefficients.py
      - pipeline/drag_table.py
      - pipeline/contracts
      - pipeline/model
      - pipeline/params.py
      - pipeline/stats
    params:
      - compare
    outs:
      - outputs/compare
      # read by the stages after it, not compared across runs: plain outputs (in git)
      - metrics/comparison.json:
          cache: false
      - metrics/model_form.json:      # per-type evidence, both schemes' distributions
          cache: false

  validate:
    cmd: >-
      python -m pipeline validate --table data/processed/table1.parquet
      --calibration metrics/calibration.json --comparison metrics/comparison.json
      --model-form metrics/model_form.json
      --params params.yaml --experiments experiments --out outputs/validation
      --metrics metrics/validation.json
    deps:
      - data/processed/table1.parquet
      - metrics/calibration.json
      - metrics/comparison.json
      - metrics/model_form.json          # each test's own type's evidence and schemes
      - experiments                     # validation.base_experiment is one of them
      - data/coefficients/drag_coefficients.csv
      - data/coefficients/drag_coefficients.meta.yaml
      # the stage's import closure (tests/unit/test_architecture.py holds it)
      - pipeline/__init__.py
      - pipeline/__main__.py
      - pipeline/cli.py
      - pipeline/errors.py
      - pipeline/io.py
      - pipeline/params.py
      - pipeline/coefficients.py
      - pipeline/drag_table.py
      - pipeline/stages/__init__.py
      - pipeline/stages/validate.py
      - pipeline/analysis
      - pipeline/contracts
      - pipeline/experiments
      - pipeline/model
      - pipeline/montecarlo
      - pipeline/physics
      - pipeline/stats
    params:
      - validation
      - simulate.mode
      - simulate.post_inflation
    outs:
      - outputs/validation/validation.parquet
      - outputs/validation/validation.png
    metrics:
      - metrics/validation.json:
          cache: false

  curves:
    cmd: python -m pipeline curves --params params.yaml --out outputs/paper/fig4_curve.parquet
    deps:
      # the stage's import closure (tests/unit/test_architecture.py holds it)
      - pipeline/__init__.py
      - pipeline/__main__.py
      - pipeline/cli.py
      - pipeline/errors.py
      - pipeline/io.py
      - pipeline/stages/__init__.py
      - pipeline/stages/curves.py
      - pipeline/analysis
      - pipeline/model
      - pipeline/params.py
    params:
      - curves
    outs:
      - outputs/paper/fig4_curve.parquet

  sample:
    foreach: ${experiments}
    do:
      cmd: >-
        python -m pipeline sample --experiment experiments/${item}.yaml
        --out outputs/${item} --calibration metrics/calibration.json
        --comparison metrics/comparison.json --model-form metrics/model_form.json
      deps:
        - data/coefficients/drag_coefficients.csv
        - data/coefficients/drag_coefficients.meta.yaml
        - data/coefficients/reefing_ratio.csv          # a reefed stage's reefing ratio -> drag-area ratio
        - data/coefficients/reefing_ratio.meta.yaml
        - metrics/calibration.json
        - metrics/comparison.json          # test-data ranges (data_domain)
        - metrics/model_form.json          # per-type evidence: the model form of the cases
        # the stage's import closure (tests/unit/test_architecture.py holds it)
        - pipeline/__init__.py
        - pipeline/__main__.py
        - pipeline/cli.py
        - pipeline/errors.py
        - pipeline/io.py
        - pipeline/stages/__init__.py
        - pipeline/stages/sample.py
        - pipeline/coefficients.py
        - pipeline/drag_table.py
        - pipeline/contracts
        - pipeline/experiments
        - pipeline/model
        - pipeline/physics
        - pipeline/stats
      params:
        - experiments/${item}.yaml:
      outs:
        - outputs/${item}/cases.parquet
        - outputs/${item}/experiment.json

  simulate:
    foreach: ${experiments}
    do:
      cmd: python -m pipeline simulate --out outputs/${item} --params params.yaml
      deps:
        - outputs/${item}/cases.parquet
        - outputs/${item}/experiment.json   # its seed draws the random histories
        # the stage's import closure (tests/unit/test_architecture.py holds it)
        - pipeline/__init__.py
        - pipeline/__main__.py
        - pipeline/cli.py
        - pipeline/errors.py
        - pipeline/io.py
        - pipeline/stages/__init__.py
        - pipeline/stages/simulate.py
        - pipeline/coefficients.py
        - pipeline/drag_table.py
        - pipeline/contracts
        - pipeline/model
        - pipeline/montecarlo
        - pipeline/params.py
        - pipeline/physics
        - pipeline/stats
      params:
        - simulate
      outs:
        # persist: a killed run resumes from its finished chunks (results/_plan.json
        # says what they were computed from; anything else is cleared)
        - outputs/${item}/results:
            persist: true
        - outputs/${item}/bands:
            persist: true
        - outputs/${item}/histories.parquet

  envelope:
    foreach: ${experiments}
    do:
      cmd: python -m pipeline envelope --out outputs/${item}
      deps:
        - outputs/${item}/results
        - outputs/${item}/bands
        - outputs/${item}/cases.parquet
        - outputs/${item}/experiment.json
        # the stage's import closure (tests/unit/test_architecture.py holds it)
        - pipeline/__init__.py
        - pipeline/__main__.py
        - pipeline/cli.py
        - pipeline/errors.py
        - pipeline/io.py
        - pipeline/stages/__init__.py
        - pipeline/stages/envelope.py
        - pipeline/coefficients.py
        - pipeline/drag_table.py
        - pipeline/contracts
        - pipeline/model
        - pipeline/montecarlo
        - pipeline/outputs
        - pipeline/params.py
        - pipeline/physics
        - pipeline/stats
      outs:
        - outputs/${item}/envelope.parquet
        - outputs/${item}/sensitivity.csv
        # every statistic (some 500 numbers), read by record and report: a plain output (in git)
        - outputs/${item}/envelope.json:
            cache: false
      metrics:
        # what runs are compared by (dvc metrics diff, dvc exp show): design loads, percentiles
        - outputs/${item}/metrics.json:
            cache: false
      plots:
        - outputs/${item}/convergence.csv:
            cache: false
            x: n_cases
            y: estimate
            title: P99.865 against the number of cases

  sobol:
    foreach: ${experiments}
    do:
      cmd: >-
        python -m pipeline sobol --experiment experiments/${item}.yaml --params params.yaml
        --calibration metrics/calibration.json --model-form metrics/model_form.json
        --out outputs/sobol/${item}.json
      deps:
        - data/coefficients/drag_coefficients.csv
        - data/coefficients/drag_coefficients.meta.yaml
        - data/coefficients/reefing_ratio.csv          # read when the experiment is validated
        - data/coefficients/reefing_ratio.meta.yaml
        - metrics/calibration.json
        - metrics/model_form.json          # the per-type model-form evidence (no test-data ranges: not read)
        # the stage's import closure (tests/unit/test_architecture.py holds it)
        - pipeline/__init__.py
        - pipeline/__main__.py
        - pipeline/cli.py
        - pipeline/errors.py
        - pipeline/io.py
        - pipeline/stages/__init__.py
        - pipeline/stages/sobol.py
        - pipeline/coefficients.py
        - pipeline/drag_table.py
        - pipeline/contracts
        - pipeline/experiments
        - pipeline/model
        - pipeline/montecarlo
        - pipeline/params.py
        - pipeline/physics
        - pipeline/stats
      params:
        - sobol
        - simulate.mode
        - simulate.post_inflation
        - experiments/${item}.yaml:
      outs:
        - outputs/sobol/${item}.json:
            cache: false

  record:
    foreach: ${experiments}
    do:
      cmd: python -m pipeline record --out outputs/${item}
      deps:
        - outputs/${item}/experiment.json
        - outputs/${item}/envelope.json
        - outputs/${item}/envelope.parquet
        - outputs/${item}/histories.parquet
        - outputs/${item}/results        # its plan must match the cases beside it
        - outputs/${item}/cases.parquet
        # the stage's import closure (tests/unit/test_architecture.py holds it)
        - pipeline/__init__.py
        - pipeline/__main__.py
        - pipeline/cli.py
        - pipeline/errors.py
        - pipeline/io.py
        - pipeline/stages/__init__.py
        - pipeline/stages/record.py
        - pipeline/coefficients.py
        - pipeline/drag_table.py
        - pipeline/contracts
        - pipeline/geometry.py
        - pipeline/model
        - pipeline/outputs
        - pipeline/physics
        - pipeline/recording
        - pipeline/stats
      outs:
        # recording.json describes the recording by its inputs. Both are plain outputs (in
        # git, as the metrics): `git checkout`, `dvc exp apply` and `dvc exp run --temp`
        # bring the recording of the outputs beside it, never an older one. The .rrd's bytes
        # differ between writes (Rerun's row ids carry the time), so only a change of its
        # inputs may rewrite it: a clean clone's `dvc repro` finds both outputs there and
        # the inputs unchanged, and leaves them, and dvc.lock, as committed.
        - outputs/${item}/recording.json:
            cache: false
        - outputs/${item}/${item}.rrd:
            cache: false

  report:
    foreach: ${experiments}
    do:
      cmd: >-
        python -m pipeline report --out outputs/${item} --metrics metrics
        --sobol outputs/sobol/${item}.json --compare outputs/compare
      deps:
        - outputs/${item}/experiment.json
        - outputs/${item}/cases.parquet
        - outputs/${item}/results
        - outputs/${item}/envelope.json
        - outputs/${item}/envelope.parquet
        - outputs/${item}/convergence.csv
        - outputs/${item}/sensitivity.csv
        - outputs/sobol/${item}.json
        - metrics/calibration.json
        - metrics/model_form.json           # the evidence section: the type's tests and law
        - metrics/validation.json           # the type's held-out tests
        - outputs/compare
        - data/coefficients/reefing_ratio.csv        # a reefed stage's reefing ratio, for the cross-check
        - data/coefficients/reefing_ratio.meta.yaml
        # the stage's import closure (tests/unit/test_architecture.py holds it)
        - pipeline/__init__.py
        - pipeline/__main__.py
        - pipeline/cli.py
        - pipeline/errors.py
        - pipeline/io.py
        - pipeline/stages/__init__.py
        - pipeline/stages/report.py
        - pipeline/coefficients.py
        - pipeline/drag_table.py
        - pipeline/contracts
        - pipeline/experiments
        - pipeline/handbook/__init__.py
        - pipeline/handbook/knacke.py
        - pipeline/handbook/staged_drag_area.py   # the reefed experiment's cross-check
        - pipeline/model
        - pipeline/outputs
        - pipeline/physics
        - pipeline/report
        - pipeline/stats
      outs:
        - outputs/${item}/report.md
        - outputs/${item}/figures

plots:
  - fig4_inflation_time:
      template: linear
      x: k_p
      y:
        outputs/compare/fig4_curve.csv: [t_inflation_paper, t_inflation_calibrated]
  - fig6_peak_force:
      x: k_t
      y:
        outputs/compare/fig6_curve.csv: [fx_max_m0, fx_max_m1_5, fx_max_m2, fx_max_m3]
  - outputs/compare/fig4_dgb_inflation_time.png
  - outputs/compare/fig5_all_types_inflation_time.png
  - outputs/compare/fig6_peak_force.png
  - outputs/calibration/calibration.png
  - outputs/validation/validation.png
