# Local runs (picked up automatically by Snakemake from workflow/profiles/default).
printshellcmds: true
show-failed-logs: true
keep-incomplete: false
rerun-incomplete: true
latency-wait: 5
