"""The reproduction's judgement: what each run shows (:mod:`.evidence`), the paper's claims with the criteria
that judge them (:mod:`.claims`), and the sensitivity of every verdict to the settings the paper leaves open
(:mod:`.sensitivity`).  :func:`cac_design.reproduce.reproduce` runs them and writes the report.
"""
