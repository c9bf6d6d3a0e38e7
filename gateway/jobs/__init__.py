"""Batch jobs on Redis with arq: records and results (store), submission (service), the worker.

Redis key names: gateway.jobs.keys. Settings: gateway.jobs.settings.JobsSettings. Routes:
gateway.routes.jobs. The queue choice and the job timeout are explained in the README, "Batch jobs".
"""
