# Many independent jobs (`mocon capture` over many inputs, `mocon eval` cases, `mocon prior-data`
# shards), run by mocon.distribute on local worker processes or as Ray tasks.

# Times a job whose worker process died (killed, out of memory, node lost) is started again within the
# same run. 0: it is reported failed and the next run resumes it from its checkpoints; a job that raised
# an error is never retried (the same input would fail again).
retries: 0

# How a Ray task reaches its files. auto: it works on the driver's paths when it sees them (a shared
# file system: the driver writes a probe file beside the outputs and the task reads it back), else its
# inputs and the outputs' resumable state travel through Ray's object store and the outputs come back
# the same way. shared: always the driver's paths. store: always the object store.
transfer: auto
