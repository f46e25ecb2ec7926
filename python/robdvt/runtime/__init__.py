"""Running the controller process and talking to it over LCM."""
