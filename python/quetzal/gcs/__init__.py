"""The ground station: the Textual terminal UI (app.py), its pictures (render.py), the vehicle
state it shows (state.py) and the `quetzal gcs` command (quetzal.cli.gcs). The link itself is
quetzal.link."""
