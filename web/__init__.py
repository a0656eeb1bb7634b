"""What the station adds to viser's page (served by `groundstation.ui.relay`)."""
