# One bus transfer or link datagram, as it crossed the wire, with the bytes before the
# communication faults and the mask of flipped bits.
uint8 DIR_TO_CHIP=0                 # master -> chip (MOSI, I2C write, UART RX of the chip)
uint8 DIR_FROM_CHIP=1               # chip -> master (MISO, I2C read, UART TX)
std_msgs/Header header
uint64 t_ns                         # sim time of the transfer [ns]
string chip                         # icm20689 | ist8310 | ms5611 | ubx_m8n | link
uint8 instance
string bus                          # spi | i2c | uart | udp
uint8 direction
uint32 sequence
uint8[] data                        # bytes on the wire (after faults)
uint8[] clean_data                  # bytes before faults
uint8[] fault_mask                  # data XOR clean_data per byte; empty when no fault acted
string[] fault_ids                  # faults that acted on this transfer
