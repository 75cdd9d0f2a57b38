"""The browser viewer of a run (``rotsins view``): a viser server showing the MJCF model posed by
the recorded truth, the schemes' estimated attitudes as ghosts, and charts of motion and errors.

Modules, one job each:
    recording.py  what is shown: a run directory, a dataset file or a live run, read lazily
    pose.py       truth epoch -> joint positions -> the pose of every body of the model
    scene.py      the 3-D scene built from the MJCF model itself, triads, ghosts
    panels.py     the GUI: playback controls, uPlot charts, the run's information
    app.py        the server: port handling, the playback loop, wiring of the above
    video.py      ``rotsins render``: MP4 or GIF through MuJoCo's offscreen renderer
"""
