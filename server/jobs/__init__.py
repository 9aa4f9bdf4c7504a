"""Background AT generation: the job runner, its reports, processes and reachability."""
