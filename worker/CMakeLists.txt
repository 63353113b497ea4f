# worker/: the LIMO pipeline (frontend, backend), the evaluators and the worker service.
