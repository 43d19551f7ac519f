trolley_add_subdirs()
