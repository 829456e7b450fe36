"""The real robot: line protocol (``PROTOCOL.md``), serial driver, controller emulator and
Arduino Mega 2560 firmware (``firmware/``). pyserial is imported only by the driver."""
