// Mounts Foxglove Studio's <App> as packages/studio-web of Foxglove Studio 1.48
// does (Root.tsx), without JSX: settings and layouts kept in localStorage,
// telemetry off, the clock shown in UTC, and only the data sources a
// recording needs (a local file and a remote file over HTTP).
(async () => {
  const studio = window; // the UMD bundle put its exports here
  const h = React.createElement;
  const SETTINGS_PREFIX = "studio.app-configuration.";

  // IAppConfiguration
  class AppConfiguration {
    constructor(defaults) {
      this.defaults = defaults;
      this.listeners = new Map();
    }
    get(key) {
      const stored = localStorage.getItem(SETTINGS_PREFIX + key);
      return stored == undefined ? this.defaults[key] : JSON.parse(stored);
    }
    async set(key, value) {
      if (value === undefined) localStorage.removeItem(SETTINGS_PREFIX + key);
      else localStorage.setItem(SETTINGS_PREFIX + key, JSON.stringify(value));
      for (const listener of this.listeners.get(key) ?? []) listener(value);
    }
    addChangeListener(key, listener) {
      if (!this.listeners.has(key)) this.listeners.set(key, new Set());
      this.listeners.get(key).add(listener);
    }
    removeChangeListener(key, listener) {
      this.listeners.get(key)?.delete(listener);
    }
  }

  // ILayoutStorage (studio-web keeps layouts in IndexedDB; same interface).
  class LayoutStorage {
    read(ns) {
      return JSON.parse(localStorage.getItem("layouts." + ns) ?? "[]");
    }
    write(ns, layouts) {
      localStorage.setItem("layouts." + ns, JSON.stringify(layouts));
    }
    async list(ns) {
      return this.read(ns).map((layout) => studio.migrateLayout(layout));
    }
    async get(ns, id) {
      const layout = this.read(ns).find((l) => l.id === id);
      return layout && studio.migrateLayout(layout);
    }
    async put(ns, layout) {
      this.write(ns, [...this.read(ns).filter((l) => l.id !== layout.id), layout]);
      return layout;
    }
    async delete(ns, id) {
      this.write(ns, this.read(ns).filter((l) => l.id !== id));
    }
    async importLayouts({ fromNamespace, toNamespace }) {
      this.write(toNamespace, [...this.read(toNamespace), ...this.read(fromNamespace)]);
      this.write(fromNamespace, []);
    }
  }

  studio.overwriteFetch();
  await studio.waitForFonts();
  await studio.initI18n();
  const S = studio.AppSetting;
  const app = h(studio.App, {
    deepLinks: [window.location.href],
    dataSources: [new studio.McapLocalDataSourceFactory(), new studio.RemoteDataSourceFactory()],
    appConfiguration: new AppConfiguration({
      [S.SHOW_DEBUG_PANELS]: false,
      [S.LAUNCH_PREFERENCE]: "web",
      [S.TELEMETRY_ENABLED]: false,
      [S.CRASH_REPORTING_ENABLED]: false,
      [S.HIDE_SIGN_IN_PROMPT]: true,
      [S.SHOW_OPEN_DIALOG_ON_STARTUP]: false,
      [S.TIMEZONE]: "UTC",
    }),
    layoutStorage: new LayoutStorage(),
    extensionLoaders: [],
    enableGlobalCss: true,
  });
  ReactDOM.render(h(React.StrictMode, null, app), document.getElementById("root"));
})().catch((error) => console.error("app.js failed", error));
