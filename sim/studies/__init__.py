"""The studies run on the world of :mod:`sim`: the paper's campaign (``campaign``, ``paper``,
``results``, ``result_files``), scenario families and their oracle (``families``, ``oracle``),
stress campaigns with search and shrinking (``stress``, ``search``, ``shrink``), tuning
(``tune``) and the safety fuzzer (``fuzz``)."""
