"""TI ADS1282 32-bit delta-sigma ADC: commands, registers, scaling (SPEC.md 3.2).

The register map and reset values are the datasheet's (SBAS418, "Register
Map"); the configuration is the thesis': pulse-SYNC, high-resolution mode,
sinc filter only at 8 kSPS (DR = 000 in sinc mode), channel 1, PGA 1, and
channel 2 once a second for the accelerometer's temperature output.
Output words are 32-bit two's complement, MSB first on the wire.
"""
from mcu_twin.compat import const

# --- commands (first byte on MOSI) ---
CMD_WAKEUP = const(0x00)
CMD_STANDBY = const(0x02)
CMD_SYNC = const(0x04)
CMD_RESET = const(0x06)
CMD_RDATAC = const(0x10)
CMD_SDATAC = const(0x11)
CMD_RDATA = const(0x12)
CMD_RREG = const(0x20)   # | address; second byte = count - 1
CMD_WREG = const(0x40)   # | address; second byte = count - 1, then data
CMD_OFSCAL = const(0x60)
CMD_GANCAL = const(0x61)

# --- registers ---
REG_ID = const(0x00)
REG_CONFIG0 = const(0x01)
REG_CONFIG1 = const(0x02)
REG_HPF0 = const(0x03)
REG_HPF1 = const(0x04)
REG_OFC0 = const(0x05)
REG_OFC1 = const(0x06)
REG_OFC2 = const(0x07)
REG_FSC0 = const(0x08)
REG_FSC1 = const(0x09)
REG_FSC2 = const(0x0A)
NUM_REGS = const(11)

# Reset values, index = address.  ID's upper nibble is factory-set: compare
# only ``ID_RESET_MASK`` bits of it.
RESET_VALUES = (0x00, 0x52, 0x08, 0x32, 0x03, 0x00, 0x00, 0x00, 0x00, 0x00, 0x40)
ID_RESET_MASK = const(0x0F)

# CONFIG0 = SYNC(0 pulse) | 1 (high-resolution) | DR=000 | PHASE 0 | FILTR=01 (sinc)
CONFIG0_RUN = const(0x41)
CONFIG1_CH1 = const(0x08)      # MUX 000 = AINP1/AINN1, CHOP on, PGA 1
CONFIG1_CH2 = const(0x18)      # MUX 001 = AINP2/AINN2 (temperature), CHOP on, PGA 1
CONFIG1_MUX_MASK = const(0x70)

FCLK_HZ = 4096000               # ADC master clock
DATA_RATE_HZ = const(8000)      # sinc-only output rate with DR = 000
SETTLE_CONVERSIONS = const(64)  # conversions after a mux/config change (8 ms)
RESET_LOW_MIN_S = 2.0 / 4096000.0  # RESET pin low >= 2 fCLK periods

# --- scaling (SPEC 3.2, thesis eq. 13-16) ---
LSB_V = 2.328306439e-9          # [V per count]
R_ACC_OHM = 150.0               # Ra
R_TEMP_OHM = 1000.0             # Rt
I_ACC_A_PER_G = 1.52e-3         # Iz [A/g]
I_TEMP_A_PER_K = 1e-6           # It [A/K]
HSCA_Z = 1.02118703464912e-8    # [g per count] = LSB/(Ra*Iz)
HSCA_T = 2.328306439e-6         # [K per count] = LSB/(Rt*It)
KELVIN_OFFSET = 273.15
V_PER_G = R_ACC_OHM * I_ACC_A_PER_G   # acceleration channel [V/g]
V_PER_K = R_TEMP_OHM * I_TEMP_A_PER_K  # temperature channel [V/K]


def decode_word(b0, b1, b2, b3):
    """32-bit two's complement, MSB first (SPEC 3.2 Decision)."""
    v = (b0 << 24) | (b1 << 16) | (b2 << 8) | b3
    if v & 0x80000000:
        v -= 0x100000000
    return v
