includes: [../secret.xml, link.xml, .env]
trees:
  T: AlwaysSuccess
