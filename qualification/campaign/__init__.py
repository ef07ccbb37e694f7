"""Monte Carlo campaigns: one mission flown many times under dispersions and faults, on a local pool or Ray.

``flight-diagrams campaign CAMPAIGN.toml`` (:mod:`.command`). One job per module:

* :mod:`.spec` reads and validates a campaign file; :mod:`.distributions` the distributions in it;
  :mod:`.parameters` what may be dispersed and how a value enters a mission file;
* :mod:`.draw` draws a run's values from its own seed and writes its mission file (:mod:`.toml_text`);
* :mod:`.runner` flies one run in a worker and returns a plain row; :mod:`.executors` the local process
  pool and Ray behind one interface; :mod:`.journal` keeps the rows as they finish (``--resume``);
* :mod:`.aggregate` the statistics, :mod:`.report` the Parquet/CSV rows, figures and the HTML report,
  :mod:`.progress` the progress bar, :mod:`.engine` the whole run.
"""
