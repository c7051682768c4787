"""See what happened: the top view, the plots, the interactive 3D report, the terminal.

Entry points (everything is made from a flight's result object alone):

- ``report.write_outputs(result, out_dir, *, movie=False)``: topview.png, the plots,
  snapshots, report.html (and flythrough.mp4).
- ``report.report_from_dir(dir)``: the same again from a saved flight folder.
- ``terminal.FlightProgress``, ``terminal.print_summary``: progress bar and summary table.
"""
