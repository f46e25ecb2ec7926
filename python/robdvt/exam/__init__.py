"""The DVT exam and the workflows built like it (`robdvt exam`, `report`, `sweep`, `demo`):
the compression test at each site, autonomous or by the simulated clinician on the virtual
fixture, verdicts, the exam's recording and its report."""
