"""Identification of the hydro unit from its own PRBS test data (seed 001), `hil-bench identify`.

    prbs.py           the M-sequence of the firmware's test, regenerated; its autocorrelation; PE order
    correlation.py    COR pulse responses with the M-sequence, COR-LS
    least_squares.py  ARX regressions, LS, RLS, ELS (ARMAX), IV, covariances
    output_error.py   maximum likelihood for white measurement noise (output error)
    order.py          loss / F-test, AIC, residual whiteness
    convert.py        ZOH inverse (matrix logarithm), Tustin inverse, Hankel realization, delta method
    record.py         a run directory's test segments (what the firmware measured and commanded)
    unit_model.py     the unit stage by stage -> physical parameters with confidence intervals
    methods.py        the other estimators on the same tests, for comparison
    validate.py       truth (the plant file's linearization), cross-validation, the tuner on both models
    scenario.py       the test plan as a bench scenario
    plots.py, report.py, cli.py

The plant side never imports the firmware (docs/DESIGN.md); the test signal's definition and the
firmware's event bits are restated in prbs.py / record.py and checked against the firmware by
tests/test_ident_firmware.py.  See docs/IDENTIFICATION.md.
"""
