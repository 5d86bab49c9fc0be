"""The paper's experiments (Tables 2-3, Figs 5-6) and the scaling study, as sweeps of independent jobs.

``protocol`` says which jobs an experiment is made of (pure data, each with a stable key), ``runner`` runs
them (sequentially, on a local process pool or as Ray tasks), ``store`` keeps one result file per finished
job so that a killed sweep resumes, ``tables`` and ``figures`` turn the results into Markdown/CSV and plotly
HTML; ``core.cli.experiment`` is ``python -m core experiment ...``.
"""
