"""``iiwa-rl``: the command line (:mod:`.main`), one module per group of subcommands
(``cmd_*``) and what they share (:mod:`.common`). The top layer of the stack."""
