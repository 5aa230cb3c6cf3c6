/* The number of links of ntsmc_chain3 (written by ntsmc/plants/fmi_xml.py). */
#define NTSMC_PLANT_N 3
/* its instantiation token, the one of its modelDescription.xml */
#define NTSMC_CHAIN_TOKEN "{723433d3-7ced-59e8-8fc9-9297f3c51aab}"
