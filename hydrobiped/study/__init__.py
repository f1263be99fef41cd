"""Studies: parameter sweeps, Monte Carlo and gain search over the bench, the
walk and the diagnosis, run in this process or on Ray (``hydrobiped sweep``).

- :mod:`.spec`: the study file (TOML) and its checks;
- :mod:`.keys`: parameters addressed by their file key, converted by the loaders;
- :mod:`.samples`: a study expanded into samples (seeded draws, grids, seeds);
- :mod:`.runners`: one sample run (bench case, walk, diagnosis) -> metrics;
- :mod:`.engine`, :mod:`.cluster`: the samples run serially or on Ray;
- :mod:`.store`: rows as Parquet, written as they finish; resume;
- :mod:`.report`: summary table, JSON, plots; :mod:`.tune`: Ray Tune gain search.
"""

from hydrobiped.study.spec import Study, load_study, study_from_dict, studies_dir

__all__ = ["Study", "load_study", "study_from_dict", "studies_dir"]
