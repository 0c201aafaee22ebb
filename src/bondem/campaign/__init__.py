"""Campaigns: many cases of one scenario, on Dask (``bondem sweep CAMPAIGN.toml --out DIR``).

* ``spec``: the campaign file, expanded into resolved cases keyed by the hash of their
  scenario (``designs``: grid, zip, explicit cases, Sobol and Latin-hypercube draws);
* ``case``: one case run by a worker into its locked, resumable folder;
* ``cluster``: a ``LocalCluster``, an existing scheduler, or SLURM/PBS (``dask-jobqueue``),
  one numba thread per worker, compiled once per host;
* ``run``: skip what is done, submit, gather, record failures;
* ``table``: the results table (Parquet and CSV), rebuilt from the case folders.

The runner knows nothing of what a campaign is for (strength envelopes, calibration): those
read the table. Dask is imported only when a campaign runs.
"""

from __future__ import annotations

from .spec import Campaign, Case, expand, load, scenario_key

__all__ = ["Campaign", "Case", "expand", "load", "scenario_key", "sweep"]


def sweep(campaign, out, options=None, **kw):
    """Run a campaign (a ``Campaign`` or the path of a campaign file) into folder ``out``;
    see ``bondem.campaign.run.sweep``.

    Parameters
    ----------
    campaign : str, os.PathLike or Campaign
        The campaign, or the path of its TOML file.
    out : str or os.PathLike
        The output folder (created; a folder of an earlier sweep is resumed).
    options : None or cluster.Options
        How to run the workers; default ``Options()`` (a local cluster).
    **kw : dict
        ``retry_failed`` (bool), ``progress`` (bool), ``warmup`` (bool), ``echo`` (callable)
        of ``bondem.campaign.run.sweep``.

    Returns
    -------
    Outcome
        The counts of cases by status, the results table and the figures drawn.
    """
    from . import run

    camp = campaign if isinstance(campaign, Campaign) else load(campaign)
    return run.sweep(camp, out, options, **kw)
