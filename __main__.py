from ggopt.cli.main import main

main()
