"""What the station adds to viser's page (served by `groundstation.service.ui.relay`)."""
