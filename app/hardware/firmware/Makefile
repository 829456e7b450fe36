# Build the ParoLab firmware for the Arduino Mega 2560 with avr-gcc and Debian's Arduino core
# (packages gcc-avr, avr-libc, arduino-core-avr):
#
#   make                          # parolab/ as committed (robot_config.h for $(ROBOT))
#   make SKETCH=/tmp/x BUILD=/tmp/x/build   # a copy with another generated robot_config.h
#   make flash PORT=/dev/ttyACM0  # needs avrdude
#
# avr-gcc 5.4's <float.h> omits DECIMAL_DIG in C++, which Debian's WString.cpp needs.
# The serial buffers are enlarged to 256 bytes (a STATE reply of 12 joints is ~250 bytes).
SKETCH  ?= parolab
BUILD   ?= build
CORE_BUILD ?= $(BUILD)/core
ARDUINO ?= /usr/share/arduino/hardware/arduino/avr
CORE    := $(ARDUINO)/cores/arduino
VARIANT := $(ARDUINO)/variants/mega
MCU     := atmega2560
PORT    ?= /dev/ttyACM0

CC      := avr-gcc
CXX     := avr-g++
DEFS    := -mmcu=$(MCU) -DF_CPU=16000000L -DARDUINO=10819 -DARDUINO_AVR_MEGA2560 -DARDUINO_ARCH_AVR \
           -DSERIAL_RX_BUFFER_SIZE=256 -DSERIAL_TX_BUFFER_SIZE=256
INCS    := -I$(SKETCH) -I$(CORE) -I$(VARIANT)
OPT     := -Os -g -ffunction-sections -fdata-sections
CFLAGS  := $(DEFS) $(INCS) $(OPT) -std=gnu11
CXXFLAGS:= $(DEFS) $(INCS) $(OPT) -std=gnu++11 -fno-exceptions -fno-threadsafe-statics -Wall -Wextra
LDFLAGS := -mmcu=$(MCU) -Os -Wl,--gc-sections

CORE_SRC := $(wildcard $(CORE)/*.c) $(wildcard $(CORE)/*.cpp) $(wildcard $(CORE)/*.S)
CORE_OBJ := $(patsubst $(CORE)/%,$(CORE_BUILD)/%.o,$(CORE_SRC))
APP_OBJ  := $(BUILD)/parolab.ino.o $(BUILD)/controller.cpp.o $(BUILD)/protocol.cpp.o

.PHONY: all size flash clean
all: $(BUILD)/parolab.hex size

$(CORE_BUILD)/%.c.o: $(CORE)/%.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -w -c $< -o $@
$(CORE_BUILD)/%.cpp.o: $(CORE)/%.cpp
	@mkdir -p $(dir $@)
	$(CXX) $(CXXFLAGS) -DDECIMAL_DIG=__DECIMAL_DIG__ -w -c $< -o $@
$(CORE_BUILD)/%.S.o: $(CORE)/%.S
	@mkdir -p $(dir $@)
	$(CC) $(DEFS) $(INCS) -x assembler-with-cpp -c $< -o $@
$(CORE_BUILD)/core.a: $(CORE_OBJ)
	avr-gcc-ar rcs $@ $^

$(BUILD)/parolab.ino.o: $(SKETCH)/parolab.ino $(wildcard $(SKETCH)/*.h)
	@mkdir -p $(BUILD)
	$(CXX) $(CXXFLAGS) -Werror -x c++ -c $< -o $@
$(BUILD)/%.cpp.o: $(SKETCH)/%.cpp $(wildcard $(SKETCH)/*.h)
	@mkdir -p $(BUILD)
	$(CXX) $(CXXFLAGS) -Werror -c $< -o $@

$(BUILD)/parolab.elf: $(APP_OBJ) $(CORE_BUILD)/core.a
	$(CC) $(LDFLAGS) -o $@ $(APP_OBJ) $(CORE_BUILD)/core.a -lm
$(BUILD)/parolab.hex: $(BUILD)/parolab.elf
	avr-objcopy -O ihex -R .eeprom $< $@

size: $(BUILD)/parolab.elf
	avr-size -C --mcu=$(MCU) $<

flash: $(BUILD)/parolab.hex
	avrdude -p $(MCU) -c wiring -P $(PORT) -b 115200 -D -U flash:w:$<:i

clean:
	rm -rf $(BUILD)
