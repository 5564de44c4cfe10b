"""The application layer: the command line, its progress display and its terminal tables.
Everything it does can be done from Python with the library; it only parses, dispatches,
shows and maps errors to exit codes."""
