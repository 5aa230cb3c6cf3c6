/* The number of links of ntsmc_chain6 (written by ntsmc/plants/fmi_xml.py). */
#define NTSMC_PLANT_N 6
/* its instantiation token, the one of its modelDescription.xml */
#define NTSMC_CHAIN_TOKEN "{01406774-880d-5fbd-9521-09e91cb7aee3}"
