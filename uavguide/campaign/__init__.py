"""Monte-Carlo campaigns: many missions x laws x models x sampled conditions, flown on Dask.

:mod:`~uavguide.campaign.schema` (the campaign file), :mod:`~uavguide.campaign.plan` (flights
and their paired conditions), :mod:`~uavguide.campaign.run` (the engine, Parquet rows),
:mod:`~uavguide.campaign.report` (report.md / report.html).  The command is
:mod:`uavguide.cli.campaign`.  Nothing here imports dask, pyarrow or matplotlib at import time.
"""
