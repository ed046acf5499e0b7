"""The gateway service: public REST API, task/job/event records in Redis, the episode loop as queued jobs."""
