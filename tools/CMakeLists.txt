# tools/: trolleyctl, trolley-sim, trolley-log, bench/. Nothing includes tools/.
trolley_add_subdirs()
