"""One workflow per command: a parsed scenario in, a result with to_json(), text() and
write(out_dir) out. The CLI modules only parse arguments and call these."""
