from maskgen.cli.main import main

main()
